#include "io/checkpoint.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <algorithm>
#include <optional>
#include <cstdio>
#include <cstring>
#include <exception>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/hdf5_io.hpp"
#include "run/rank_reduce.hpp"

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
  std::vector<int> record_slot;                  // format 5
  std::vector<std::int64_t> record_rank_counts;  // format 5
  std::vector<std::int64_t> local_sizes, local_ints;
  std::vector<double> local_reals;

  //! Format 4 and 5 hash (and write) the records and rank runs first; 2 and 3 hash them last.
  //! Arrays a format lacks are empty and add no bytes.
  std::int64_t checksum(std::int64_t version) const {
    Checksum c;
    const auto records_and_runs = [&] {
      c.add(record_carrier);
      c.add(record_partner);
      c.add(record_value);
      c.add(record_slot);
      c.add(record_rank_counts);
      c.add(local_sizes);  // empty (no bytes) in format 2: its checksums still hold
      c.add(local_ints);
      c.add(local_reals);
    };
    if (version >= 4) records_and_runs();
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
    if (version < 4) records_and_runs();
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

// Encoding of a rank's run in /rank_local.
// ints:  list rows, list slots, reference rows, rebuild count, ghost stages S, the S send-list
//        lengths, then the send lists, the list's offsets (rows + 1) and its neighbors (slots)
// reals: list cutoff_skin, rebuild box lo, length, strain_rate (3 each), rebuild skin, max_cutoff,
//        then the reference positions (3 per row); formats 3 and 4 had the tangential history
//        (3 per slot) before the positions, format 5 has it in the records only
namespace {

//! One rank's /rank_local runs in the encoding above, read piecewise from the contact module's
//! arrays (host mirrors: the arrays themselves on a host build) instead of copied out: what the
//! checkpoint writer streams, and what capture_rank_local copies into two vectors.
class RankLocalRuns {
 public:
  explicit RankLocalRuns(const ContactModule& contacts) {
    const neighbor::NeighborList& list = contacts.forces().list();
    const neighbor::RebuildReference reference = contacts.criterion().reference();
    if (list.count > 0) {
      offsets_ = Kokkos::create_mirror_view_and_copy(HostSpace(), list.offsets);
      neighbors_ = Kokkos::create_mirror_view_and_copy(HostSpace(), list.neighbors);
    }
    positions_ = Kokkos::create_mirror_view_and_copy(HostSpace(), reference.position);
    const std::vector<std::vector<int>> sends =
        contacts.exchange() ? contacts.exchange()->send_lists() : std::vector<std::vector<int>>{};
    int_head_ = {list.count, static_cast<std::int64_t>(neighbors_.extent(0)),
                 static_cast<std::int64_t>(positions_.extent(0)), reference.builds,
                 static_cast<std::int64_t>(sends.size())};
    for (const auto& send : sends) int_head_.push_back(static_cast<std::int64_t>(send.size()));
    for (const auto& send : sends) int_head_.insert(int_head_.end(), send.begin(), send.end());
    real_head_ = {list.cutoff_skin};
    for (const Vec3* v : {&reference.box.lo, &reference.box.length, &reference.box.strain_rate})
      for (int d = 0; d < 3; ++d) real_head_.push_back((*v)[d]);
    real_head_.push_back(reference.skin);
    real_head_.push_back(reference.max_cutoff);
  }
  std::int64_t int_count() const {
    return static_cast<std::int64_t>(int_head_.size() + offsets_.extent(0) + neighbors_.extent(0));
  }
  std::int64_t real_count() const {
    return static_cast<std::int64_t>(real_head_.size() + 3 * positions_.extent(0));
  }
  //! Elements [first, first + count) of the int run into `out`.
  void ints(std::int64_t first, std::int64_t count, std::int64_t* out) const {
    const std::int64_t head = static_cast<std::int64_t>(int_head_.size()),
                       offsets = static_cast<std::int64_t>(offsets_.extent(0));
    for (std::int64_t k = first; k < first + count; ++k)
      *out++ = k < head ? int_head_[static_cast<std::size_t>(k)]
                        : k < head + offsets ? offsets_(k - head) : neighbors_(k - head - offsets);
  }
  void reals(std::int64_t first, std::int64_t count, double* out) const {
    const std::int64_t head = static_cast<std::int64_t>(real_head_.size());
    for (std::int64_t k = first; k < first + count; ++k)
      *out++ = k < head ? real_head_[static_cast<std::size_t>(k)] : positions_((k - head) / 3, (k - head) % 3);
  }

 private:
  std::vector<std::int64_t> int_head_;  //!< the counts and the ghost send lists
  std::vector<double> real_head_;       //!< cutoff skin and the rebuild reference's box and radii
  decltype(Kokkos::create_mirror_view_and_copy(HostSpace(), IndexView())) offsets_, neighbors_;
  decltype(Kokkos::create_mirror_view_and_copy(HostSpace(), VectorView())) positions_;
};

}  // namespace

void capture_rank_local(const ContactModule& contacts, std::vector<std::int64_t>& ints, std::vector<double>& reals) {
  const RankLocalRuns runs(contacts);
  ints.resize(static_cast<std::size_t>(runs.int_count()));
  reals.resize(static_cast<std::size_t>(runs.real_count()));
  runs.ints(0, runs.int_count(), ints.data());
  runs.reals(0, runs.real_count(), reals.data());
}

physics::SlotVectorView history_from_records(std::int64_t slots, const RecordSlice& records) {
  physics::SlotVectorView history("tangential_history", static_cast<std::size_t>(slots));
  const auto host = Kokkos::create_mirror_view(history);  // zero-filled, like the View
  for (std::size_t k = 0; k < records.count; ++k) {
    const int signed_slot = records.slot[k];
    // The record is the carrier relative to the partner; the slot holds its row relative to the
    // other: the same value where the row carries the pair, its negative where not (exact).
    const bool row_carries = signed_slot >= 0;
    const std::int64_t s = row_carries ? signed_slot : -1 - static_cast<std::int64_t>(signed_slot);
    if (s >= slots)
      throw std::runtime_error("pair record " + std::to_string(k) + " names slot " + std::to_string(s) +
                               " of a neighbor list of " + std::to_string(slots) + " slots");
    for (int d = 0; d < 3; ++d) host(s, d) = row_carries ? records.value[3 * k + d] : -records.value[3 * k + d];
  }
  Kokkos::deep_copy(history, host);
  return history;
}

void adopt_rank_local(const std::int64_t* ints, std::size_t int_count, const double* reals, std::size_t real_count,
                      const RecordSlice* records, Checkpoint& c) {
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
  const std::size_t history_reals = records ? 0 : 3 * static_cast<std::size_t>(slots),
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
  try {
    c.tangential_history = records ? history_from_records(slots, *records)
                                   : to_device_rows<physics::SlotVectorView>(
                                         std::vector<double>(reals + 12, reals + 12 + history_reals), "tangential_history");
  } catch (const std::runtime_error&) {
    fail();
  }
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
template <class T>
MPI_Datatype mpi_type();
template <>
MPI_Datatype mpi_type<double>() { return MPI_DOUBLE; }
template <>
MPI_Datatype mpi_type<std::int64_t>() { return MPI_INT64_T; }
template <>
MPI_Datatype mpi_type<std::int32_t>() { return MPI_INT32_T; }

template <class T>
void release(std::vector<T>& v) {
  std::vector<T>().swap(v);
}

std::int64_t block_rows = 1 << 15;
constexpr int kRowsTag = 7301;

//! The datasets of a checkpoint, each with the rows of every rank of `comm` in rank order, into
//! rank 0's file, block by block: a rank fills at most block_rows rows into one buffer and sends
//! them (rank 0 writes its own), so the memory a checkpoint adds on any rank is one block, not a
//! copy of the state, and rank 0 never holds another rank's arrays. Every block is hashed into
//! the content checksum on its way into the file, in the format's order (HostArrays::checksum).
//! A failed write on rank 0 is kept and the other ranks' rows are still received, so that no
//! rank waits forever; rank 0 reports it after the last dataset.
class RankRows {
 public:
  //! `file`: rank 0's file, null on the other ranks and on rank 0 when it could not be created.
  RankRows(MPI_Comm comm, const h5::File* file) : comm_(comm), file_(file) {
    if (comm_ != MPI_COMM_NULL) {
      MPI_Comm_rank(comm_, &rank_);
      MPI_Comm_size(comm_, &ranks_);
    }
  }

  //! Dataset `name` of `group` (rank 0's handle) of every rank's `local_rows` rows of `columns`
  //! values; fill(first, count, out) gives this rank's rows [first, first + count); done() is
  //! called once this rank's rows are out (rank 0: in its file), e.g. to free them.
  template <class T, class Fill, class Done>
  void dataset(hid_t group, const char* name, std::int64_t local_rows, int columns, Fill fill, Done done) {
    std::vector<std::int64_t> rows(static_cast<std::size_t>(ranks_), local_rows);
    if (ranks_ > 1) MPI_Gather(&local_rows, 1, MPI_INT64_T, rows.data(), 1, MPI_INT64_T, 0, comm_);
    // One MPI message per block: its element count must fit an int.
    const std::int64_t block = ranks_ > 1 ? std::min(block_rows, (std::int64_t{1} << 28) / columns) : block_rows;
    const std::int64_t most = rank_ == 0 ? *std::max_element(rows.begin(), rows.end()) : local_rows;
    std::vector<T> buffer(static_cast<std::size_t>(std::min(most, block) * columns));
    if (rank_ != 0) {
      for (std::int64_t first = 0; first < local_rows; first += block) {
        const std::int64_t count = std::min(block, local_rows - first);
        fill(first, count, buffer.data());
        MPI_Send(buffer.data(), static_cast<int>(count * columns), mpi_type<T>(), 0, kRowsTag, comm_);
      }
      done();
      return;
    }
    std::int64_t total = 0;
    for (std::int64_t r : rows) total += r;
    total_ = total;
    std::optional<h5::RowSink> sink;
    guarded([&] {
      if (file_) sink.emplace(*file_, group, name, total, columns, native_type<T>());
    });
    std::int64_t offset = 0;
    for (int r = 0; r < ranks_; ++r) {
      const std::int64_t mine = rows[static_cast<std::size_t>(r)];
      for (std::int64_t first = 0; first < mine; first += block) {
        const std::int64_t count = std::min(block, mine - first);
        if (r == 0) {
          fill(first, count, buffer.data());
        } else {
          MPI_Recv(buffer.data(), static_cast<int>(count * columns), mpi_type<T>(), r, kRowsTag, comm_,
                   MPI_STATUS_IGNORE);
        }
        sum_.add(buffer.data(), static_cast<std::size_t>(count * columns));
        if (sink) guarded([&] { sink->write(offset, count, buffer.data()); });
        offset += count;
      }
      if (r == 0) done();
    }
  }
  template <class T, class Fill>
  void dataset(hid_t group, const char* name, std::int64_t local_rows, int columns, Fill fill) {
    dataset<T>(group, name, local_rows, columns, fill, [] {});
  }
  //! The first `rows` rows of a View (3 columns when rank 2), through a host mirror (the View
  //! itself on a host build: no copy).
  template <class T, class View>
  void view(hid_t group, const char* name, const View& v, std::int64_t rows) {
    const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), v);
    if constexpr (View::rank == 1) {
      dataset<T>(group, name, rows, 1, [&](std::int64_t first, std::int64_t count, T* out) {
        for (std::int64_t k = 0; k < count; ++k) out[k] = static_cast<T>(host(first + k));
      });
    } else {
      dataset<T>(group, name, rows, 3, [&](std::int64_t first, std::int64_t count, T* out) {
        for (std::int64_t k = 0; k < count; ++k)
          for (int d = 0; d < 3; ++d) out[3 * k + d] = host(first + k, d);
      });
    }
  }
  //! A host vector of `columns` values a row, freed once it is out.
  template <class T>
  void vector(hid_t group, const char* name, std::vector<T>& v, int columns) {
    dataset<T>(
        group, name, static_cast<std::int64_t>(v.size()) / columns, columns,
        [&](std::int64_t first, std::int64_t count, T* out) {
          std::copy(v.begin() + first * columns, v.begin() + (first + count) * columns, out);
        },
        [&] { release(v); });
  }

  std::int64_t checksum() const { return sum_.value(); }
  //! Rank 0: the rows of every rank in the last dataset.
  std::int64_t total() const { return total_; }
  //! Rank 0: the first failure of its file (null when every write went through).
  std::exception_ptr error() const { return error_; }
  void fail(std::exception_ptr e) {
    if (!error_) error_ = e;
  }

 private:
  template <class Write>
  void guarded(Write write) {
    if (error_) return;
    try {
      write();
    } catch (...) {
      error_ = std::current_exception();
    }
  }

  MPI_Comm comm_;
  int rank_ = 0, ranks_ = 1;
  const h5::File* file_;
  Checksum sum_;
  std::exception_ptr error_;
  std::int64_t total_ = 0;
};

//! The groups of a checkpoint file (rank 0's handles; -1 elsewhere).
struct Groups {
  h5::Handle particles, records, neighbor, rebuild, rank_local;
};

//! Rank 0's attributes and extras, after the datasets.
void write_header(const h5::File& f, const Groups& g, const SimulationState& state, const ContactModule& contacts,
                  const CheckpointExtras& extras, int ranks, const neighbor::NeighborList& list,
                  const neighbor::RebuildReference& rebuild, std::int64_t particles, std::int64_t checksum) {
  const hid_t root = f.id();
  std::array<int, 3> grid{{1, 1, 1}};
  if (ranks > 1 && contacts.exchange()) grid = contacts.exchange()->decomposition().grid();
  h5::write_attribute(f, root, "format_version", kCheckpointFormatVersion);
  h5::write_attribute(f, root, "ranks", static_cast<std::int64_t>(ranks));
  h5::write_attribute(f, root, "grid", std::array<double, 3>{{static_cast<double>(grid[0]),
                                                              static_cast<double>(grid[1]),
                                                              static_cast<double>(grid[2])}});
  h5::write_attribute(f, root, "particles", particles);
  h5::write_attribute(f, root, "step", static_cast<std::int64_t>(state.step));
  h5::write_attribute(f, root, "time", state.time);
  h5::write_attribute(f, root, "timestep", state.timestep);
  h5::write_attribute(f, root, "friction", contacts.forces().params().friction);
  h5::write_attribute(f, root, "box_lo", array3(state.box.lo));
  h5::write_attribute(f, root, "box_length", array3(state.box.length));
  h5::write_attribute(f, root, "strain_rate", array3(state.box.strain_rate));
  h5::write_attribute(f, root, "content_checksum", checksum);
  h5::write_attribute(f, g.neighbor, "method", contacts.settings().method);
  h5::write_attribute(f, g.neighbor, "levels", static_cast<std::int64_t>(contacts.levels_in_use()));
  h5::write_attribute(f, g.neighbor, "skin", contacts.settings().skin);
  h5::write_attribute(f, g.neighbor, "cutoff_skin", list.cutoff_skin);
  h5::write_attribute(f, g.neighbor, "rows", static_cast<std::int64_t>(list.count));
  h5::write_attribute(f, g.rebuild, "box_lo", array3(rebuild.box.lo));
  h5::write_attribute(f, g.rebuild, "box_length", array3(rebuild.box.length));
  h5::write_attribute(f, g.rebuild, "strain_rate", array3(rebuild.box.strain_rate));
  h5::write_attribute(f, g.rebuild, "skin", rebuild.skin);
  h5::write_attribute(f, g.rebuild, "max_cutoff", rebuild.max_cutoff);
  h5::write_attribute(f, g.rebuild, "builds", static_cast<std::int64_t>(rebuild.builds));
  const h5::Handle e = f.create_group("extras");
  std::vector<std::string> number_keys, string_keys, string_values;
  std::vector<double> number_values;
  for (const auto& [k, v] : extras.numbers) {
    number_keys.push_back(k);
    number_values.push_back(v);
  }
  for (const auto& [k, v] : extras.strings) {
    string_keys.push_back(k);
    string_values.push_back(v);
  }
  const std::int64_t values = static_cast<std::int64_t>(number_values.size());
  h5::write_strings(f, e, "number_keys", number_keys);
  h5::write_rows(f, e, "number_values", h5::RowBlock{0, values, values}, 1, number_values.data());
  h5::write_strings(f, e, "string_keys", string_keys);
  h5::write_strings(f, e, "string_values", string_values);
}

}  // namespace

std::int64_t set_checkpoint_block_rows(std::int64_t rows) {
  if (rows < 1) throw std::invalid_argument("set_checkpoint_block_rows: at least one row");
  const std::int64_t before = block_rows;
  block_rows = rows;
  return before;
}

void write_checkpoint_file(const std::string& path, const SimulationState& state, const ContactModule& contacts,
                           const CheckpointExtras& extras, MPI_Comm comm) {
  const int ranks = ranks_of(comm);
  int rank = 0;
  if (comm != MPI_COMM_NULL) MPI_Comm_rank(comm, &rank);
  const bool one_rank = ranks == 1;
  // One rank stores its list and rebuild reference as they are; several store none (each rank's
  // goes into its /rank_local run) and an empty list: one offset, 0. The history is the records.
  const neighbor::NeighborList list = one_rank ? contacts.forces().list() : neighbor::NeighborList{};
  const neighbor::RebuildReference rebuild = one_rank ? contacts.criterion().reference() : neighbor::RebuildReference{};

  std::string temporary;
  std::optional<h5::File> f;
  Groups g;
  std::exception_ptr early;
  if (rank == 0) {
    try {
      temporary = h5::temporary_name(path, MPI_COMM_NULL);
      f.emplace(h5::File::create(temporary, MPI_COMM_NULL, path));
      g.particles = f->create_group("particles");
      g.records = f->create_group("records");
      g.neighbor = f->create_group("neighbor");
      g.rebuild = f->create_group("rebuild");
      g.rank_local = f->create_group("rank_local");
    } catch (...) {
      early = std::current_exception();
    }
  }
  RankRows out(one_rank ? MPI_COMM_NULL : comm, early ? nullptr : (f ? &*f : nullptr));
  if (early) out.fail(early);

  const Particles& p = state.particles;
  const std::int64_t n = p.size();
  const auto extent = [](const auto& view) { return static_cast<std::int64_t>(view.extent(0)); };
  // Format 4's order: first what exists only for the checkpoint (the pair records and each rank's
  // encoded contact state, made now and freed as soon as they are out), while the file image is
  // still small; then the particle arrays, which the run holds anyway.
  {  // the tangential history as pair records by global id with their slots, streamed from the Views
    IntView slots;
    const PairRecords r = contacts.forces().history_records(p, &slots);
    const auto slot = Kokkos::create_mirror_view_and_copy(HostSpace(), slots);
    const auto ids = Kokkos::create_mirror_view_and_copy(HostSpace(), p.id);
    const auto carrier = Kokkos::create_mirror_view_and_copy(HostSpace(), r.carrier);
    const auto partner = Kokkos::create_mirror_view_and_copy(HostSpace(), r.partner);
    const auto value = Kokkos::create_mirror_view_and_copy(HostSpace(), r.value);
    out.dataset<GlobalId>(g.records, "carrier", r.count, 1, [&](std::int64_t first, std::int64_t count, GlobalId* o) {
      for (std::int64_t k = 0; k < count; ++k) o[k] = ids(carrier(first + k));
    });
    out.dataset<GlobalId>(g.records, "partner", r.count, 1, [&](std::int64_t first, std::int64_t count, GlobalId* o) {
      for (std::int64_t k = 0; k < count; ++k) o[k] = partner(first + k);
    });
    out.dataset<double>(g.records, "value", r.count, 3, [&](std::int64_t first, std::int64_t count, double* o) {
      for (std::int64_t k = 0; k < count; ++k)
        for (int d = 0; d < 3; ++d) o[3 * k + d] = value(first + k, d);
    });
    out.dataset<std::int32_t>(g.records, "slot", r.count, 1, [&](std::int64_t first, std::int64_t count, std::int32_t* o) {
      for (std::int64_t k = 0; k < count; ++k) o[k] = slot(first + k);
    });
    std::vector<std::int64_t> record_counts{r.count};
    out.vector(g.records, "rank_counts", record_counts, 1);
  }
  {  // each rank's own contact state (several ranks; empty datasets for one), streamed
    std::optional<RankLocalRuns> runs;
    if (!one_rank) runs.emplace(contacts);
    std::vector<std::int64_t> sizes;
    if (runs) sizes = {runs->int_count(), runs->real_count()};
    out.vector(g.rank_local, "sizes", sizes, 1);
    out.dataset<std::int64_t>(g.rank_local, "ints", runs ? runs->int_count() : 0, 1,
                              [&](std::int64_t first, std::int64_t count, std::int64_t* o) { runs->ints(first, count, o); });
    out.dataset<double>(g.rank_local, "reals", runs ? runs->real_count() : 0, 1,
                        [&](std::int64_t first, std::int64_t count, double* o) { runs->reals(first, count, o); });
  }

#if defined(__GLIBC__)
  // The records' arrays, just freed, are holes in the heap that would stay resident under the
  // file image as it grows: back to the system (perf/RESULTS.md, "Memory").
  malloc_trim(0);
#endif
  out.view<std::int64_t>(g.particles, "id", p.id, n);
  const std::int64_t particles = out.total();  // of every rank (rank 0)
  out.view<double>(g.particles, "position", p.position, n);
  out.view<double>(g.particles, "velocity", p.velocity, n);
  out.view<double>(g.particles, "angular_velocity", p.angular_velocity, n);
  out.view<double>(g.particles, "force", p.force, n);
  out.view<double>(g.particles, "torque", p.torque, n);
  out.view<double>(g.particles, "radius", p.radius, n);
  out.view<double>(g.particles, "mass", p.mass, n);
  out.view<double>(g.particles, "inertia", p.inertia, n);
  out.view<std::int32_t>(g.particles, "level", p.level, n);
  out.view<std::int32_t>(g.particles, "flags", p.flags, n);
  if (one_rank) {
    out.view<std::int32_t>(g.neighbor, "offsets", list.offsets, extent(list.offsets));
    out.view<std::int32_t>(g.neighbor, "neighbors", list.neighbors, extent(list.neighbors));
  } else {
    std::vector<std::int32_t> offsets(rank == 0 ? 1 : 0, 0);
    out.vector(g.neighbor, "offsets", offsets, 1);
    std::vector<std::int32_t> none;
    out.vector(g.neighbor, "neighbors", none, 1);
  }
  out.view<double>(g.rebuild, "reference_position", rebuild.position, extent(rebuild.position));
  std::vector<std::int64_t> counts{n};
  out.vector(g.particles, "rank_counts", counts, 1);
  std::vector<std::int32_t> levels{contacts.levels_in_use()};
  out.vector(g.neighbor, "rank_levels", levels, 1);
  // Rank 0 ends the file (or keeps the first error); then every rank learns how it went.
  std::exception_ptr error;
  if (rank == 0) {
    if (!out.error()) {
      try {
        write_header(*f, g, state, contacts, extras, ranks, list, rebuild, particles, out.checksum());
      } catch (...) {
        out.fail(std::current_exception());
      }
    }
    g = Groups{};  // every handle of the file closed before f.close()
    if (!out.error()) {
      try {
        f->close();
        h5::publish(temporary, path, MPI_COMM_NULL);
      } catch (...) {
        out.fail(std::current_exception());
      }
    }
    error = out.error();
    if (error) {
      f.reset();
      if (!temporary.empty()) std::remove(temporary.c_str());
    }
  }
  if (one_rank) {
    if (error) std::rethrow_exception(error);
    return;
  }
  int failed = 0;  // 1: an error, 2: a WriteError (the OS refused the write)
  std::string why;
  if (error) {
    try {
      std::rethrow_exception(error);
    } catch (const WriteError& e) {
      failed = 2;
      why = e.what();
    } catch (const std::exception& e) {
      failed = 1;
      why = e.what();
    } catch (...) {
      failed = 1;
      why = "checkpoint '" + path + "': an unknown error";
    }
  }
  MPI_Bcast(&failed, 1, MPI_INT, 0, comm);
  if (!failed) return;
  // Every rank throws rank 0's message: whichever prints first may end the others (MPI_Abort).
  int length = static_cast<int>(why.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, comm);
  why.resize(static_cast<std::size_t>(length));
  MPI_Bcast(why.data(), length, MPI_CHAR, 0, comm);
  if (failed == 2) throw WriteError(why);
  throw std::runtime_error(why);
}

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
      if (version < 5) a.history = h5::read_doubles(f, g, "tangential_history", 3);
      a.rank_levels = h5::read_ints(f, g, "rank_levels", 1);
      const bool built = c.list.count > 0;  // a multi-rank file stores no global list
      c.list_stored = built;
      if (built && (c.list.count != n || a.offsets.size() != static_cast<std::size_t>(n) + 1 ||
                    a.offsets.back() != static_cast<int>(a.neighbors.size())))
        fail("the neighbor list does not match the particle count");
      if (version < 5 && a.history.size() != 3 * a.neighbors.size())
        fail("the tangential history does not match the list");
    }
    {
      const h5::Handle g = f.open_group("records");
      a.record_carrier = h5::read_int64s(f, g, "carrier", 1);
      a.record_partner = h5::read_int64s(f, g, "partner", 1);
      a.record_value = h5::read_doubles(f, g, "value", 3);
      if (a.record_partner.size() != a.record_carrier.size() || a.record_value.size() != 3 * a.record_carrier.size())
        fail("the pair records are inconsistent");
      if (version >= 5) {
        a.record_slot = h5::read_ints(f, g, "slot", 1);
        a.record_rank_counts = h5::read_int64s(f, g, "rank_counts", 1);
        std::int64_t sum = 0;
        for (std::int64_t k : a.record_rank_counts) sum += k;
        if (a.record_slot.size() != a.record_carrier.size() || sum != static_cast<std::int64_t>(a.record_carrier.size()))
          fail("the pair records' slots or per-rank counts do not match the records");
      }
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
          a.rank_levels.size() != static_cast<std::size_t>(c.ranks) ||
          (version >= 5 && a.record_rank_counts.size() != static_cast<std::size_t>(c.ranks)))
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
    if (h5::read_int_attribute(f, root, "content_checksum") != a.checksum(version))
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
    if (version >= 5) {  // the one-rank list's history from its records; none with several ranks
      if (c.list_stored)
        c.tangential_history = history_from_records(
            static_cast<std::int64_t>(c.list.neighbors.extent(0)),
            RecordSlice{a.record_slot.data(), a.record_value.data(), a.record_slot.size()});
    } else {
      c.tangential_history = to_device_rows<physics::SlotVectorView>(a.history, "tangential_history");
      release(a.history);
    }
    c.rebuild.position = to_device_rows(a.reference_position, "neighbor::reference_position");
    release(a.reference_position);
    c.rank_counts = std::move(a.rank_counts);
    c.rank_levels = std::move(a.rank_levels);
    c.record_carrier = std::move(a.record_carrier);
    c.record_partner = std::move(a.record_partner);
    c.record_value = std::move(a.record_value);
    c.record_slot = std::move(a.record_slot);
    c.record_rank_counts = std::move(a.record_rank_counts);
    c.format_version = version;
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
