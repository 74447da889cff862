#include "io/checkpoint.hpp"

#include <algorithm>
#include <optional>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "io/hdf5_io.hpp"

namespace polydem::app {

namespace {

using IndexView = Kokkos::View<int*, MemSpace>;

//! FNV-1a over the bytes of every array, in a fixed order: a file whose data were damaged
//! after HDF5 accepted it (a flipped bit, a partial copy) is refused instead of run.
class Checksum {
 public:
  template <class T>
  void add(const std::vector<T>& v) {
    add(v.data(), v.size());
  }
  template <class T>
  void add(const T* values, std::size_t count) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(values);
    for (std::size_t k = 0; k < count * sizeof(T); ++k) hash_ = (hash_ ^ bytes[k]) * 1099511628211ULL;
  }
  std::int64_t value() const {
    std::int64_t out;
    std::memcpy(&out, &hash_, sizeof out);
    return out;
  }

 private:
  std::uint64_t hash_ = 1469598103934665603ULL;
};

std::vector<Vec3> unflatten(const std::vector<double>& v) {
  std::vector<Vec3> out(v.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i)
    for (int d = 0; d < 3; ++d) out[i][d] = v[3 * i + d];
  return out;
}
template <class View>
std::vector<double> to_host_rows(const View& view) {
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
  std::vector<double> out(3 * host.extent(0));
  for (std::size_t k = 0; k < host.extent(0); ++k)
    for (int d = 0; d < 3; ++d) out[3 * k + d] = host(k, d);
  return out;
}
template <class View = VectorView>
View to_device_rows(const std::vector<double>& rows, const std::string& label) {
  View view(label, rows.size() / 3);
  const auto host = Kokkos::create_mirror_view(view);
  for (std::size_t k = 0; k < host.extent(0); ++k)
    for (int d = 0; d < 3; ++d) host(k, d) = rows[3 * k + d];
  Kokkos::deep_copy(view, host);
  return view;
}
std::vector<int> to_host(const IndexView& view) {
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
  return std::vector<int>(host.data(), host.data() + host.extent(0));
}
IndexView to_device(const std::vector<int>& v, const std::string& label) {
  IndexView view(label, v.size());
  const auto host = Kokkos::create_mirror_view(view);
  std::copy(v.begin(), v.end(), host.data());
  Kokkos::deep_copy(view, host);
  return view;
}

std::array<double, 3> array3(const Vec3& v) { return {{v[0], v[1], v[2]}}; }
Vec3 vec3(const std::array<double, 3>& a) { return Vec3{{a[0], a[1], a[2]}}; }

//! One block of the checkpoint in host memory, in the order the checksum visits them.
struct HostArrays {
  std::vector<std::int64_t> id;
  std::vector<double> position, velocity, angular_velocity, force, torque, radius, mass, inertia;
  std::vector<int> level, flags;
  std::vector<int> offsets, neighbors;
  std::vector<double> history, reference_position;
  std::vector<std::int64_t> rank_counts, record_carrier, record_partner;
  std::vector<int> rank_levels;
  std::vector<double> record_value;
  std::vector<std::int64_t> local_sizes, local_ints;
  std::vector<double> local_reals;

  std::int64_t checksum() const {
    Checksum c;
    c.add(id);
    for (const auto* v : {&position, &velocity, &angular_velocity, &force, &torque, &radius, &mass, &inertia})
      c.add(*v);
    c.add(level);
    c.add(flags);
    c.add(offsets);
    c.add(neighbors);
    c.add(history);
    c.add(reference_position);
    c.add(rank_counts);
    c.add(rank_levels);
    c.add(record_carrier);
    c.add(record_partner);
    c.add(record_value);
    c.add(local_sizes);  // empty (no bytes) in format 2: its checksums still hold
    c.add(local_ints);
    c.add(local_reals);
    return c.value();
  }
};

}  // namespace

void capture_history_records(const SimulationState& state, const ContactModule& contacts, std::vector<GlobalId>& carrier,
                             std::vector<GlobalId>& partner, std::vector<double>& value) {
  const PairRecords r = contacts.forces().history_records(state.particles);
  const auto ids = Kokkos::create_mirror_view_and_copy(HostSpace(), state.particles.id);
  const auto c = Kokkos::create_mirror_view_and_copy(HostSpace(), r.carrier);
  const auto p = Kokkos::create_mirror_view_and_copy(HostSpace(), r.partner);
  const auto v = Kokkos::create_mirror_view_and_copy(HostSpace(), r.value);
  carrier.reserve(carrier.size() + static_cast<std::size_t>(r.count));
  partner.reserve(partner.size() + static_cast<std::size_t>(r.count));
  value.reserve(value.size() + 3 * static_cast<std::size_t>(r.count));
  for (int k = 0; k < r.count; ++k) {
    carrier.push_back(ids(c(k)));
    partner.push_back(p(k));
    for (int d = 0; d < 3; ++d) value.push_back(v(k, d));
  }
}

Checkpoint capture_checkpoint(const SimulationState& state, const ContactModule& contacts, CheckpointExtras extras) {
  Checkpoint c;
  c.state = state;
  c.list = contacts.forces().list();
  c.list_stored = c.list.count == state.particles.size();  // built (a rank with no particle too)
  c.tangential_history = contacts.forces().tangential_history();
  c.rebuild = contacts.criterion().reference();
  c.friction = contacts.forces().params().friction;
  c.neighbor_method = contacts.settings().method;
  c.neighbor_levels = contacts.levels_in_use();
  c.skin = contacts.settings().skin;
  c.extras = std::move(extras);
  c.ranks = 1;
  c.rank_counts = {static_cast<std::int64_t>(state.particles.size())};
  c.rank_levels = {c.neighbor_levels};
  capture_history_records(state, contacts, c.record_carrier, c.record_partner, c.record_value);
  return c;
}

// Encoding of a rank's run in /rank_local.
// ints:  list rows, list slots, reference rows, rebuild count, ghost stages S, the S send-list
//        lengths, then the send lists, the list's offsets (rows + 1) and its neighbors (slots)
// reals: list cutoff_skin, rebuild box lo, length, strain_rate (3 each), rebuild skin, max_cutoff,
//        then the tangential history (3 per slot) and the reference positions (3 per row)
void capture_rank_local(const ContactModule& contacts, std::vector<std::int64_t>& ints, std::vector<double>& reals) {
  const neighbor::NeighborList& list = contacts.forces().list();
  const neighbor::RebuildReference reference = contacts.criterion().reference();
  const std::vector<int> offsets = list.count > 0 ? to_host(list.offsets) : std::vector<int>{};
  const std::vector<int> neighbors = list.count > 0 ? to_host(list.neighbors) : std::vector<int>{};
  const std::vector<double> history = to_host_rows(contacts.forces().tangential_history());
  const std::vector<double> positions = to_host_rows(reference.position);
  const std::vector<std::vector<int>> sends =
      contacts.exchange() ? contacts.exchange()->send_lists() : std::vector<std::vector<int>>{};
  ints = {list.count, static_cast<std::int64_t>(neighbors.size()), static_cast<std::int64_t>(positions.size() / 3),
          reference.builds, static_cast<std::int64_t>(sends.size())};
  for (const auto& send : sends) ints.push_back(static_cast<std::int64_t>(send.size()));
  for (const auto& send : sends) ints.insert(ints.end(), send.begin(), send.end());
  ints.insert(ints.end(), offsets.begin(), offsets.end());
  ints.insert(ints.end(), neighbors.begin(), neighbors.end());
  reals = {list.cutoff_skin};
  for (const Vec3* v : {&reference.box.lo, &reference.box.length, &reference.box.strain_rate})
    for (int d = 0; d < 3; ++d) reals.push_back((*v)[d]);
  reals.push_back(reference.skin);
  reals.push_back(reference.max_cutoff);
  reals.insert(reals.end(), history.begin(), history.end());
  reals.insert(reals.end(), positions.begin(), positions.end());
}

void adopt_rank_local(const std::int64_t* ints, std::size_t int_count, const double* reals, std::size_t real_count,
                      Checkpoint& c) {
  const auto fail = [] { throw std::runtime_error("the rank's /rank_local run is inconsistent"); };
  std::size_t k = 0;
  const auto next_int = [&] {
    if (k >= int_count) fail();
    return ints[k++];
  };
  const std::int64_t rows = next_int(), slots = next_int(), reference_rows = next_int(), builds = next_int(),
                     stages = next_int();
  if (rows < 0 || slots < 0 || reference_rows < 0 || stages < 0 || stages > 6) fail();
  std::vector<std::int64_t> send_sizes;
  for (std::int64_t s = 0; s < stages; ++s) send_sizes.push_back(next_int());
  c.ghost_send_lists.clear();
  for (std::int64_t size : send_sizes) {
    if (size < 0 || k + static_cast<std::size_t>(size) > int_count) fail();
    c.ghost_send_lists.emplace_back(ints + k, ints + k + size);
    k += static_cast<std::size_t>(size);
  }
  const std::size_t offset_count = rows > 0 ? static_cast<std::size_t>(rows) + 1 : 0;
  if (k + offset_count + static_cast<std::size_t>(slots) != int_count) fail();
  const std::vector<int> offsets(ints + k, ints + k + offset_count);
  k += offset_count;
  const std::vector<int> neighbors(ints + k, ints + int_count);
  if (rows > 0 && (offsets.front() != 0 || offsets.back() != slots)) fail();
  const std::size_t history_reals = 3 * static_cast<std::size_t>(slots),
                    position_reals = 3 * static_cast<std::size_t>(reference_rows);
  if (real_count != 12 + history_reals + position_reals) fail();
  c.list.count = static_cast<int>(rows);
  c.list_stored = true;  // this rank's own list, empty or not
  c.list.cutoff_skin = reals[0];
  c.list.offsets = to_device(rows > 0 ? offsets : std::vector<int>{0}, "neighbor::offsets");
  c.list.neighbors = to_device(neighbors, "neighbor::neighbors");
  c.rebuild.box.lo = Vec3{{reals[1], reals[2], reals[3]}};
  c.rebuild.box.length = Vec3{{reals[4], reals[5], reals[6]}};
  c.rebuild.box.strain_rate = Vec3{{reals[7], reals[8], reals[9]}};
  c.rebuild.skin = reals[10];
  c.rebuild.max_cutoff = reals[11];
  c.rebuild.builds = builds;
  c.tangential_history = to_device_rows<physics::SlotVectorView>(
      std::vector<double>(reals + 12, reals + 12 + history_reals), "tangential_history");
  c.rebuild.position = to_device_rows(std::vector<double>(reals + 12 + history_reals, reals + real_count),
                                      "neighbor::reference_position");
}

namespace {

template <class T>
hid_t native_type();
template <>
hid_t native_type<double>() { return H5T_NATIVE_DOUBLE; }
template <>
hid_t native_type<std::int64_t>() { return H5T_NATIVE_INT64; }
template <>
hid_t native_type<std::int32_t>() { return H5T_NATIVE_INT32; }

//! Dataset `name` of `rows` × `columns` values of T, filled block by block by
//! fill(first_row, row_count, out) into a buffer of at most block_rows rows: the memory a
//! checkpoint adds is one block, not a copy of the state. With `f` null the blocks are only
//! hashed into `sum` (the checksum pass), with `sum` null only written.
std::int64_t block_rows = 1 << 15;
template <class T, class Fill>
void stream_rows(const h5::File* f, hid_t group, const char* name, std::int64_t rows, int columns, Checksum* sum,
                 Fill fill) {
  std::optional<h5::RowSink> sink;
  if (f) sink.emplace(*f, group, name, rows, columns, native_type<T>());
  std::vector<T> buffer(static_cast<std::size_t>(std::min(rows, block_rows) * columns));
  for (std::int64_t first = 0; first < rows; first += block_rows) {
    const std::int64_t count = std::min(block_rows, rows - first);
    fill(first, count, buffer.data());
    if (sum) sum->add(buffer.data(), static_cast<std::size_t>(count * columns));
    if (sink) sink->write(first, count, buffer.data());
  }
}
//! The first `rows` rows of a View (3 columns when rank 2), through a host mirror (the View itself
//! on a host build: no copy).
template <class T, class View>
void stream_view(const h5::File* f, hid_t group, const char* name, const View& view, std::int64_t rows,
                 Checksum* sum) {
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
  if constexpr (View::rank == 1) {
    stream_rows<T>(f, group, name, rows, 1, sum, [&](std::int64_t first, std::int64_t count, T* out) {
      for (std::int64_t k = 0; k < count; ++k) out[k] = static_cast<T>(host(first + k));
    });
  } else {
    stream_rows<T>(f, group, name, rows, 3, sum, [&](std::int64_t first, std::int64_t count, T* out) {
      for (std::int64_t k = 0; k < count; ++k)
        for (int d = 0; d < 3; ++d) out[3 * k + d] = host(first + k, d);
    });
  }
}
template <class T>
void stream_vector(const h5::File* f, hid_t group, const char* name, const std::vector<T>& v, int columns,
                   Checksum* sum) {
  if (!f) {  // contiguous already: hashed in place
    sum->add(v);
    return;
  }
  stream_rows<T>(f, group, name, static_cast<std::int64_t>(v.size()) / columns, columns, sum,
                 [&](std::int64_t first, std::int64_t count, T* out) {
                   std::copy(v.begin() + first * columns, v.begin() + (first + count) * columns, out);
                 });
}
template <class T>
void release(std::vector<T>& v) {
  std::vector<T>().swap(v);
}

//! The groups of a checkpoint file (null handles in the checksum pass).
struct Groups {
  hid_t particles = -1, records = -1, neighbor = -1, rebuild = -1, rank_local = -1;
};

//! Every array of the checkpoint in the order the content checksum visits them
//! (HostArrays::checksum), hashed (f null) or written (then `drop`: the records and rank runs
//! are written first and freed as soon as they are in the file, so that they and the finished
//! file image are not in memory together).
void stream_arrays(const h5::File* f, const Groups& g, Checkpoint& c, bool drop, Checksum* sum) {
  const Particles& p = c.state.particles;
  const std::int64_t n = p.size();
  const auto extent = [](const auto& view) { return static_cast<std::int64_t>(view.extent(0)); };
  // Written (f), a vector is freed at once when `drop` (hashing leaves it).
  const auto vector = [&](hid_t group, const char* name, auto& v, int columns, bool freed) {
    stream_vector(f, group, name, v, columns, sum);
    if (f && drop && freed) release(v);
  };
  const auto records = [&] {
    vector(g.records, "carrier", c.record_carrier, 1, true);
    vector(g.records, "partner", c.record_partner, 1, true);
    vector(g.records, "value", c.record_value, 3, true);
  };
  const auto rank_runs = [&] {
    vector(g.rank_local, "sizes", c.local_sizes, 1, false);
    vector(g.rank_local, "ints", c.local_ints, 1, true);
    vector(g.rank_local, "reals", c.local_reals, 1, true);
  };
  if (f) {  // writing: the host vectors first
    records();
    rank_runs();
  }
  stream_view<std::int64_t>(f, g.particles, "id", p.id, n, sum);
  stream_view<double>(f, g.particles, "position", p.position, n, sum);
  stream_view<double>(f, g.particles, "velocity", p.velocity, n, sum);
  stream_view<double>(f, g.particles, "angular_velocity", p.angular_velocity, n, sum);
  stream_view<double>(f, g.particles, "force", p.force, n, sum);
  stream_view<double>(f, g.particles, "torque", p.torque, n, sum);
  stream_view<double>(f, g.particles, "radius", p.radius, n, sum);
  stream_view<double>(f, g.particles, "mass", p.mass, n, sum);
  stream_view<double>(f, g.particles, "inertia", p.inertia, n, sum);
  stream_view<std::int32_t>(f, g.particles, "level", p.level, n, sum);
  stream_view<std::int32_t>(f, g.particles, "flags", p.flags, n, sum);
  stream_view<std::int32_t>(f, g.neighbor, "offsets", c.list.offsets, extent(c.list.offsets), sum);
  stream_view<std::int32_t>(f, g.neighbor, "neighbors", c.list.neighbors, extent(c.list.neighbors), sum);
  stream_view<double>(f, g.neighbor, "tangential_history", c.tangential_history, extent(c.tangential_history), sum);
  stream_view<double>(f, g.rebuild, "reference_position", c.rebuild.position, extent(c.rebuild.position), sum);
  stream_vector(f, g.particles, "rank_counts", c.rank_counts, 1, sum);
  stream_vector(f, g.neighbor, "rank_levels", c.rank_levels, 1, sum);
  if (!f) {  // hashing: in the checksum's order
    records();
    rank_runs();
  }
}

void write_checkpoint(const std::string& path, Checkpoint& c, bool drop);

}  // namespace

void write_checkpoint_file(const std::string& path, Checkpoint&& c) { write_checkpoint(path, c, true); }

std::int64_t set_checkpoint_block_rows(std::int64_t rows) {
  if (rows < 1) throw std::invalid_argument("set_checkpoint_block_rows: at least one row");
  const std::int64_t before = block_rows;
  block_rows = rows;
  return before;
}

namespace {

void write_checkpoint(const std::string& path, Checkpoint& c, bool drop) {
  const std::int64_t n = c.state.particles.size();
  Checksum sum;
  stream_arrays(nullptr, Groups{}, c, false, &sum);  // the checksum pass: reads, allocates one block
  const std::string temporary = h5::temporary_name(path, MPI_COMM_NULL);
  try {
    h5::File f = h5::File::create(temporary, MPI_COMM_NULL, path);
    const hid_t root = f.id();
    const auto block = [](std::size_t rows) {
      return h5::RowBlock{0, static_cast<std::int64_t>(rows), static_cast<std::int64_t>(rows)};
    };
    {  // every handle of the file closed before f.close()
    const h5::Handle particles = f.create_group("particles"), records = f.create_group("records"),
                     neighbor = f.create_group("neighbor"), rebuild = f.create_group("rebuild"),
                     rank_local = f.create_group("rank_local");
    stream_arrays(&f, Groups{particles, records, neighbor, rebuild, rank_local}, c, drop, nullptr);

    h5::write_attribute(f, root, "format_version", kCheckpointFormatVersion);
    h5::write_attribute(f, root, "ranks", static_cast<std::int64_t>(c.ranks));
    h5::write_attribute(f, root, "grid", std::array<double, 3>{{static_cast<double>(c.grid[0]),
                                                                static_cast<double>(c.grid[1]),
                                                                static_cast<double>(c.grid[2])}});
    h5::write_attribute(f, root, "particles", n);
    h5::write_attribute(f, root, "step", static_cast<std::int64_t>(c.state.step));
    h5::write_attribute(f, root, "time", c.state.time);
    h5::write_attribute(f, root, "timestep", c.state.timestep);
    h5::write_attribute(f, root, "friction", c.friction);
    h5::write_attribute(f, root, "box_lo", array3(c.state.box.lo));
    h5::write_attribute(f, root, "box_length", array3(c.state.box.length));
    h5::write_attribute(f, root, "strain_rate", array3(c.state.box.strain_rate));
    h5::write_attribute(f, root, "content_checksum", sum.value());
    h5::write_attribute(f, neighbor, "method", c.neighbor_method);
    h5::write_attribute(f, neighbor, "levels", static_cast<std::int64_t>(c.neighbor_levels));
    h5::write_attribute(f, neighbor, "skin", c.skin);
    h5::write_attribute(f, neighbor, "cutoff_skin", c.list.cutoff_skin);
    h5::write_attribute(f, neighbor, "rows", static_cast<std::int64_t>(c.list.count));
    h5::write_attribute(f, rebuild, "box_lo", array3(c.rebuild.box.lo));
    h5::write_attribute(f, rebuild, "box_length", array3(c.rebuild.box.length));
    h5::write_attribute(f, rebuild, "strain_rate", array3(c.rebuild.box.strain_rate));
    h5::write_attribute(f, rebuild, "skin", c.rebuild.skin);
    h5::write_attribute(f, rebuild, "max_cutoff", c.rebuild.max_cutoff);
    h5::write_attribute(f, rebuild, "builds", static_cast<std::int64_t>(c.rebuild.builds));
    {
      const h5::Handle g = f.create_group("extras");
      std::vector<std::string> number_keys, string_keys, string_values;
      std::vector<double> number_values;
      for (const auto& [k, v] : c.extras.numbers) {
        number_keys.push_back(k);
        number_values.push_back(v);
      }
      for (const auto& [k, v] : c.extras.strings) {
        string_keys.push_back(k);
        string_values.push_back(v);
      }
      h5::write_strings(f, g, "number_keys", number_keys);
      h5::write_rows(f, g, "number_values", block(number_values.size()), 1, number_values.data());
      h5::write_strings(f, g, "string_keys", string_keys);
      h5::write_strings(f, g, "string_values", string_values);
    }
    }
    f.close();
    h5::publish(temporary, path, MPI_COMM_NULL);
  } catch (...) {
    std::remove(temporary.c_str());
    throw;
  }
}

}  // namespace

Checkpoint load_checkpoint(const std::string& path, std::int64_t expected_particles) {
  const auto fail = [&path](const std::string& what) -> void {
    throw std::runtime_error("checkpoint '" + path + "': " + what);
  };
  try {
    const h5::File f = h5::File::open_read(path);
    const hid_t root = f.id();
    if (!H5Aexists(root, "format_version")) fail("no format_version attribute: not a polydem checkpoint");
    const std::int64_t version = h5::read_int_attribute(f, root, "format_version");
    if (version < kCheckpointOldestReadVersion || version > kCheckpointFormatVersion)
      fail("format version " + std::to_string(version) + ", this polydem reads versions " +
           std::to_string(kCheckpointOldestReadVersion) + " to " + std::to_string(kCheckpointFormatVersion));
    const std::int64_t n = h5::read_int_attribute(f, root, "particles");
    if (expected_particles >= 0 && n != expected_particles)
      fail("holds " + std::to_string(n) + " particles, expected " + std::to_string(expected_particles));

    Checkpoint c;
    HostArrays a;
    {
      const h5::Handle g = f.open_group("particles");
      a.id = h5::read_int64s(f, g, "id", 1);
      a.position = h5::read_doubles(f, g, "position", 3);
      a.velocity = h5::read_doubles(f, g, "velocity", 3);
      a.angular_velocity = h5::read_doubles(f, g, "angular_velocity", 3);
      a.force = h5::read_doubles(f, g, "force", 3);
      a.torque = h5::read_doubles(f, g, "torque", 3);
      a.radius = h5::read_doubles(f, g, "radius", 1);
      a.mass = h5::read_doubles(f, g, "mass", 1);
      a.inertia = h5::read_doubles(f, g, "inertia", 1);
      a.level = h5::read_ints(f, g, "level", 1);
      a.flags = h5::read_ints(f, g, "flags", 1);
      a.rank_counts = h5::read_int64s(f, g, "rank_counts", 1);
      const std::size_t rows = static_cast<std::size_t>(n);
      for (std::size_t size : {a.id.size(), a.radius.size(), a.mass.size(), a.inertia.size(), a.level.size(),
                               a.flags.size(), a.position.size() / 3, a.velocity.size() / 3,
                               a.angular_velocity.size() / 3, a.force.size() / 3, a.torque.size() / 3})
        if (size != rows)
          fail("a /particles dataset has " + std::to_string(size) + " rows, the particle count is " +
               std::to_string(n));
    }
    {
      const h5::Handle g = f.open_group("neighbor");
      c.neighbor_method = h5::read_string_attribute(f, g, "method");
      c.neighbor_levels = static_cast<int>(h5::read_int_attribute(f, g, "levels"));
      c.skin = h5::read_double_attribute(f, g, "skin");
      c.list.cutoff_skin = h5::read_double_attribute(f, g, "cutoff_skin");
      c.list.count = static_cast<int>(h5::read_int_attribute(f, g, "rows"));
      a.offsets = h5::read_ints(f, g, "offsets", 1);
      a.neighbors = h5::read_ints(f, g, "neighbors", 1);
      a.history = h5::read_doubles(f, g, "tangential_history", 3);
      a.rank_levels = h5::read_ints(f, g, "rank_levels", 1);
      const bool built = c.list.count > 0;  // a multi-rank file stores no global list
      c.list_stored = built;
      if (built && (c.list.count != n || a.offsets.size() != static_cast<std::size_t>(n) + 1 ||
                    a.offsets.back() != static_cast<int>(a.neighbors.size())))
        fail("the neighbor list does not match the particle count");
      if (a.history.size() != 3 * a.neighbors.size()) fail("the tangential history does not match the list");
    }
    {
      const h5::Handle g = f.open_group("records");
      a.record_carrier = h5::read_int64s(f, g, "carrier", 1);
      a.record_partner = h5::read_int64s(f, g, "partner", 1);
      a.record_value = h5::read_doubles(f, g, "value", 3);
      if (a.record_partner.size() != a.record_carrier.size() || a.record_value.size() != 3 * a.record_carrier.size())
        fail("the pair records are inconsistent");
    }
    c.ranks = static_cast<int>(h5::read_int_attribute(f, root, "ranks"));
    {
      const auto g = h5::read_vec3_attribute(f, root, "grid");
      c.grid = {{static_cast<int>(g[0]), static_cast<int>(g[1]), static_cast<int>(g[2])}};
    }
    {
      std::int64_t sum = 0;
      for (std::int64_t k : a.rank_counts) sum += k;
      if (c.ranks < 1 || a.rank_counts.size() != static_cast<std::size_t>(c.ranks) || sum != n ||
          a.rank_levels.size() != static_cast<std::size_t>(c.ranks))
        fail("the per-rank counts do not match the particle count and the rank count");
    }
    {
      const h5::Handle g = f.open_group("rebuild");
      c.rebuild.box.lo = vec3(h5::read_vec3_attribute(f, g, "box_lo"));
      c.rebuild.box.length = vec3(h5::read_vec3_attribute(f, g, "box_length"));
      c.rebuild.box.strain_rate = vec3(h5::read_vec3_attribute(f, g, "strain_rate"));
      c.rebuild.skin = h5::read_double_attribute(f, g, "skin");
      c.rebuild.max_cutoff = h5::read_double_attribute(f, g, "max_cutoff");
      c.rebuild.builds = h5::read_int_attribute(f, g, "builds");
      a.reference_position = h5::read_doubles(f, g, "reference_position", 3);
    }
    {
      const h5::Handle g = f.open_group("extras");
      const auto number_keys = h5::read_strings(f, g, "number_keys");
      const auto number_values = h5::read_doubles(f, g, "number_values", 1);
      const auto string_keys = h5::read_strings(f, g, "string_keys");
      const auto string_values = h5::read_strings(f, g, "string_values");
      if (number_keys.size() != number_values.size() || string_keys.size() != string_values.size())
        fail("the extras block is inconsistent");
      for (std::size_t k = 0; k < number_keys.size(); ++k) c.extras.numbers[number_keys[k]] = number_values[k];
      for (std::size_t k = 0; k < string_keys.size(); ++k) c.extras.strings[string_keys[k]] = string_values[k];
    }
    if (version >= 3) {
      const h5::Handle g = f.open_group("rank_local");
      a.local_sizes = h5::read_int64s(f, g, "sizes", 1);
      a.local_ints = h5::read_int64s(f, g, "ints", 1);
      a.local_reals = h5::read_doubles(f, g, "reals", 1);
      std::int64_t int_sum = 0, real_sum = 0;
      for (std::size_t r = 0; r + 1 < a.local_sizes.size(); r += 2) {
        int_sum += a.local_sizes[r];
        real_sum += a.local_sizes[r + 1];
      }
      if ((!a.local_sizes.empty() && a.local_sizes.size() != 2 * static_cast<std::size_t>(c.ranks)) ||
          int_sum != static_cast<std::int64_t>(a.local_ints.size()) ||
          real_sum != static_cast<std::int64_t>(a.local_reals.size()))
        fail("the /rank_local sizes do not match its data or the rank count");
    }
    if (h5::read_int_attribute(f, root, "content_checksum") != a.checksum())
      fail("content checksum mismatch: the data are damaged");

    // Each array moves on as soon as it is converted: a restart's memory peak is this load.
    {
      HostParticles p;
      p.id = std::move(a.id);
      for (auto [from, to] : {std::pair{&a.position, &p.position}, {&a.velocity, &p.velocity},
                              {&a.angular_velocity, &p.angular_velocity}, {&a.force, &p.force}, {&a.torque, &p.torque}}) {
        *to = unflatten(*from);
        release(*from);
      }
      p.radius = std::move(a.radius);
      p.mass = std::move(a.mass);
      p.inertia = std::move(a.inertia);
      p.level = std::move(a.level);
      p.flags = std::move(a.flags);
      c.state.particles.copy_from_host(p);
    }
    c.state.box.lo = vec3(h5::read_vec3_attribute(f, root, "box_lo"));
    c.state.box.length = vec3(h5::read_vec3_attribute(f, root, "box_length"));
    c.state.box.strain_rate = vec3(h5::read_vec3_attribute(f, root, "strain_rate"));
    c.state.step = h5::read_int_attribute(f, root, "step");
    c.state.time = h5::read_double_attribute(f, root, "time");
    c.state.timestep = h5::read_double_attribute(f, root, "timestep");
    c.friction = h5::read_double_attribute(f, root, "friction");
    c.list.offsets = to_device(a.offsets, "neighbor::offsets");
    release(a.offsets);
    c.list.neighbors = to_device(a.neighbors, "neighbor::neighbors");
    release(a.neighbors);
    c.tangential_history = to_device_rows<physics::SlotVectorView>(a.history, "tangential_history");
    release(a.history);
    c.rebuild.position = to_device_rows(a.reference_position, "neighbor::reference_position");
    release(a.reference_position);
    c.rank_counts = std::move(a.rank_counts);
    c.rank_levels = std::move(a.rank_levels);
    c.record_carrier = std::move(a.record_carrier);
    c.record_partner = std::move(a.record_partner);
    c.record_value = std::move(a.record_value);
    c.local_sizes = std::move(a.local_sizes);
    c.local_ints = std::move(a.local_ints);
    c.local_reals = std::move(a.local_reals);
    return c;
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    if (what.rfind("checkpoint '", 0) == 0) throw;
    fail(what);  // an HDF5-level message: prefix the checkpoint it concerns
  }
  throw std::logic_error("unreachable");
}

}  // namespace polydem::app
