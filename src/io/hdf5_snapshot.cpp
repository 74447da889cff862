#include "io/hdf5_snapshot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <regex>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/hdf5_io.hpp"
#include "physics/contact_statistics.hpp"

namespace polydem::app {

namespace {

namespace fs = std::filesystem;

const std::regex& snapshot_pattern() {
  static const std::regex pattern(R"(snapshot_(\d+)\.h5)");
  return pattern;
}

//! Row-major n×3 copy of a host vector field.
std::vector<double> flatten(const std::vector<Vec3>& v) {
  std::vector<double> out(3 * v.size());
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int d = 0; d < 3; ++d) out[3 * i + d] = v[i][d];
  return out;
}

std::vector<double> flatten(const physics::SlotVectorView& view) {
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
  std::vector<double> out(3 * host.extent(0));
  for (std::size_t k = 0; k < host.extent(0); ++k)
    for (int d = 0; d < 3; ++d) out[3 * k + d] = host(k, d);
  return out;
}

template <class View>
std::vector<typename View::non_const_value_type> to_vector(const View& view) {
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
  return std::vector<typename View::non_const_value_type>(host.data(), host.data() + host.extent(0));
}

std::array<double, 3> array3(const Vec3& v) { return {{v[0], v[1], v[2]}}; }

//! The snapshot already in `path` (for a continued series), read on this process alone.
SnapshotInfo read_info(const std::string& path) {
  const h5::File f = h5::File::open_read(path);
  SnapshotInfo info;
  info.step = h5::read_int_attribute(f, f.id(), "step");
  info.time = h5::read_double_attribute(f, f.id(), "time");
  info.particles = h5::read_int_attribute(f, f.id(), "particles");
  info.contacts = h5::read_int_attribute(f, f.id(), "contacts");
  info.file = fs::path(path).filename().string();
  return info;
}

}  // namespace

std::string SnapshotWriter::file_name(std::int64_t step) {
  char name[64];
  std::snprintf(name, sizeof name, "snapshot_%010lld.h5", static_cast<long long>(step));
  return name;
}

SnapshotWriter::SnapshotWriter(std::string directory, MPI_Comm comm, Series series)
    : directory_(std::move(directory)), comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
  if (rank_ == 0) {
    create_output_directory(directory_);
    for (const auto& entry : fs::directory_iterator(directory_)) {
      const std::string name = entry.path().filename().string();
      if (!std::regex_match(name, snapshot_pattern())) continue;
      if (series == Series::fresh) {
        fs::remove(entry.path());
        continue;
      }
      try {
        series_.push_back(read_info(entry.path().string()));
      } catch (const std::runtime_error& e) {
        // A damaged file of the earlier run stays out of the series (and is overwritten when
        // its step comes again); the series is still usable.
        std::fprintf(stderr, "polydem: snapshot series: skipping %s\n", e.what());
      }
    }
    if (series == Series::fresh) fs::remove(xdmf_path());
    std::sort(series_.begin(), series_.end(),
              [](const SnapshotInfo& a, const SnapshotInfo& b) { return a.step < b.step; });
  }
  MPI_Barrier(comm_);  // the directory exists (and is clean) before any rank writes into it
}

std::string SnapshotWriter::write(const SimulationState& state, const physics::ContactForces& forces,
                                  Kokkos::View<int*, MemSpace> counts) {
  const Particles& particles = state.particles;
  const HostParticles p = particles.copy_to_host();
  if (counts.extent(0) == 0 && particles.size() > 0) counts = forces.contact_counts(particles, state.box);
  std::vector<int> contact_count = to_vector(counts);
  contact_count.resize(p.size());
  const physics::ContactRecords records = forces.contact_records(particles, state.box);

  // Contacts by global id: the records name particle indices of this rank, ghosts included.
  const std::vector<GlobalId> all_ids = to_vector(particles.id);
  const std::vector<int> record_i = to_vector(records.i), record_j = to_vector(records.j);
  std::vector<std::int64_t> id_i(record_i.size()), id_j(record_j.size());
  for (std::size_t k = 0; k < record_i.size(); ++k) {
    id_i[k] = all_ids[static_cast<std::size_t>(record_i[k])];
    id_j[k] = all_ids[static_cast<std::size_t>(record_j[k])];
  }
  const std::vector<double> normal = flatten(records.normal_force);
  const std::vector<double> normal_magnitude = to_vector(physics::normal_force_magnitudes(records));

  const std::string path = directory_ + "/" + file_name(state.step);
  const std::string temporary = h5::temporary_name(path, comm_);
  const h5::RowBlock particle_rows = h5::row_block(static_cast<std::int64_t>(p.size()), comm_);
  const h5::RowBlock contact_rows = h5::row_block(records.count, comm_);
  try {
    h5::File f = h5::File::create(temporary, comm_, path);
    h5::write_attribute(f, f.id(), "format_version", kSnapshotFormatVersion);
    h5::write_attribute(f, f.id(), "units", std::string("SI"));
    h5::write_attribute(f, f.id(), "step", static_cast<std::int64_t>(state.step));
    h5::write_attribute(f, f.id(), "time", state.time);
    h5::write_attribute(f, f.id(), "timestep", state.timestep);
    h5::write_attribute(f, f.id(), "box_lo", array3(state.box.lo));
    h5::write_attribute(f, f.id(), "box_length", array3(state.box.length));
    h5::write_attribute(f, f.id(), "strain_rate", array3(state.box.strain_rate));
    h5::write_attribute(f, f.id(), "particles", particle_rows.total);
    h5::write_attribute(f, f.id(), "contacts", contact_rows.total);
    {
      const h5::Handle g = f.create_group("particles");
      h5::write_rows(f, g, "id", particle_rows, 1, p.id.data());
      h5::write_rows(f, g, "position", particle_rows, 3, flatten(p.position).data());
      h5::write_rows(f, g, "velocity", particle_rows, 3, flatten(p.velocity).data());
      h5::write_rows(f, g, "angular_velocity", particle_rows, 3, flatten(p.angular_velocity).data());
      h5::write_rows(f, g, "radius", particle_rows, 1, p.radius.data());
      h5::write_rows(f, g, "level", particle_rows, 1, p.level.data());
      h5::write_rows(f, g, "contacts", particle_rows, 1, contact_count.data());
      h5::write_rows(f, g, "force", particle_rows, 3, flatten(p.force).data());
    }
    {
      const h5::Handle g = f.create_group("contacts");
      h5::write_rows(f, g, "id_i", contact_rows, 1, id_i.data());
      h5::write_rows(f, g, "id_j", contact_rows, 1, id_j.data());
      h5::write_rows(f, g, "normal_force", contact_rows, 3, normal.data());
      h5::write_rows(f, g, "normal_force_magnitude", contact_rows, 1, normal_magnitude.data());
      h5::write_rows(f, g, "tangential_force", contact_rows, 3, flatten(records.tangential_force).data());
      h5::write_rows(f, g, "overlap", contact_rows, 1, to_vector(records.overlap).data());
      h5::write_rows(f, g, "branch", contact_rows, 3, flatten(records.branch).data());
    }
    f.close();
  } catch (...) {
    // A parallel file is on disk already: no partial snapshot stays behind. (A one-rank file is
    // built in memory and close() removes what it could not write.)
    if (rank_ == 0) std::remove(temporary.c_str());
    throw;
  }
  h5::publish(temporary, path, comm_);

  if (rank_ == 0) {
    series_.erase(std::remove_if(series_.begin(), series_.end(),
                                 [&](const SnapshotInfo& s) { return s.step >= state.step; }),
                  series_.end());
    series_.push_back(SnapshotInfo{state.step, state.time, file_name(state.step), particle_rows.total,
                                   contact_rows.total});
    write_xdmf();
  }
  last_written_step_ = state.step;
  MPI_Barrier(comm_);  // the sidecar names the new snapshot before any rank goes on
  return path;
}

void SnapshotWriter::write_xdmf() const {
  AtomicFile file(xdmf_path());
  std::ostream& out = file.stream();
  out << std::setprecision(17);
  out << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n"
      << " <Domain>\n  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const SnapshotInfo& s : series_) {
    const std::string n = std::to_string(s.particles);
    const auto item = [&](const std::string& dims, const char* type, int precision, const std::string& dataset) {
      std::ostringstream o;
      o << "     <DataItem Dimensions=\"" << dims << "\" NumberType=\"" << type << "\" Precision=\"" << precision
        << "\" Format=\"HDF\">" << s.file << ":/particles/" << dataset << "</DataItem>\n";
      return o.str();
    };
    const auto attribute = [&](const char* name, bool vector, const char* type, int precision) {
      out << "    <Attribute Name=\"" << name << "\" AttributeType=\"" << (vector ? "Vector" : "Scalar")
          << "\" Center=\"Node\">\n"
          << item(vector ? n + " 3" : n, type, precision, name) << "    </Attribute>\n";
    };
    out << "   <Grid Name=\"step_" << s.step << "\" GridType=\"Uniform\">\n"
        << "    <Time Value=\"" << s.time << "\"/>\n"
        << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n"
        << "    <Geometry GeometryType=\"XYZ\">\n"
        << item(n + " 3", "Float", 8, "position") << "    </Geometry>\n";
    attribute("radius", false, "Float", 8);
    attribute("velocity", true, "Float", 8);
    attribute("angular_velocity", true, "Float", 8);
    attribute("force", true, "Float", 8);
    attribute("id", false, "Int", 8);
    attribute("level", false, "Int", 4);
    attribute("contacts", false, "Int", 4);
    out << "   </Grid>\n";
  }
  out << "  </Grid>\n </Domain>\n</Xdmf>\n";
  file.commit();
}

SnapshotOutput::SnapshotOutput(std::shared_ptr<SnapshotWriter> writer, std::int64_t interval_steps,
                               std::shared_ptr<const ContactModule> contacts, StrainMeasure strain,
                               double strain_interval)
    : writer_(std::move(writer)), interval_(interval_steps), contacts_(std::move(contacts)),
      strain_(std::move(strain)), strain_interval_(strain_interval) {
  const bool by_strain = strain_ && strain_interval_ > 0.0;
  if (interval_ < 0 || (interval_ == 0 && !by_strain))
    throw std::invalid_argument("SnapshotOutput: give an interval of at least one step or a strain interval");
}

bool SnapshotOutput::strain_due(const SimulationState& state) {
  if (!strain_ || strain_interval_ <= 0.0) return false;
  const long long mark = static_cast<long long>(std::floor(strain_(state) / strain_interval_ + 1e-9));
  if (mark <= strain_mark_) return false;
  strain_mark_ = mark;
  return true;
}

void SnapshotOutput::write_once(const SimulationState& state) {
  if (writer_->last_written_step() == state.step) return;
  contacts_->refresh_ghosts(state);
  writer_->write(state, contacts_->forces(), contacts_->contact_counts(state));
}

// After the set-up force pass: a stage's first snapshot has its forces and contact forces.
void SnapshotOutput::after_setup(SimulationState& state) {
  if (strain_ && strain_interval_ > 0.0) {
    strain_mark_ = static_cast<long long>(std::floor(strain_(state) / strain_interval_ + 1e-9));
    write_once(state);  // the start of the strain series
    return;
  }
  // Later stages start on the step an earlier stage ended on: write it once.
  if (interval_ > 0 && state.step % interval_ == 0) write_once(state);
}

StepReads SnapshotOutput::reads_of_step(const SimulationState& state) const {
  const bool by_step = interval_ > 0 && (state.step + 1) % interval_ == 0;
  // The strain is the box's, already that of the step's end: the test strain_due() will make.
  const bool by_strain = strain_ && strain_interval_ > 0.0 &&
                         static_cast<long long>(std::floor(strain_(state) / strain_interval_ + 1e-9)) > strain_mark_;
  return StepReads{false, by_step || by_strain};
}

void SnapshotOutput::end_of_step(SimulationState& state) {
  const bool by_step = interval_ > 0 && state.step % interval_ == 0;
  const bool by_strain = strain_due(state);  // always evaluated: it keeps the strain mark current
  if (by_step || by_strain) write_once(state);
}

}  // namespace polydem::app
