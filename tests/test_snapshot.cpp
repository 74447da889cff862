// HDF5 snapshots read back with the HDF5 C API: the documented layout, particles and contacts
// equal to the run's state, per-contact forces that add up to each particle's force, and the
// XDMF sidecar's series.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "run/contact_module.hpp"
#include "io/hdf5_snapshot.hpp"
#include "contact_test_rig.hpp"
#include "packing_fixture.hpp"

using namespace polydem;
using namespace polydem::testing;
namespace fs = std::filesystem;

namespace {

fs::path fresh_directory(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("polydem_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

template <class T>
std::vector<T> read_dataset(hid_t file, const std::string& name, hid_t type, std::vector<hsize_t>& dims) {
  const hid_t d = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  EXPECT_GE(d, 0) << name;
  const hid_t space = H5Dget_space(d);
  dims.assign(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)), 0);
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  hsize_t n = 1;
  for (hsize_t x : dims) n *= x;
  std::vector<T> out(n);
  if (n > 0) EXPECT_GE(H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), 0) << name;
  H5Sclose(space);
  H5Dclose(d);
  return out;
}

template <class T>
T read_attribute(hid_t object, const char* name, hid_t type) {
  T value{};
  const hid_t a = H5Aopen(object, name, H5P_DEFAULT);
  EXPECT_GE(a, 0) << name;
  H5Aread(a, type, &value);
  H5Aclose(a);
  return value;
}

//! A dense packing with its contact module set up (list built, forces of the set-up pass).
struct Packing {
  app::SimulationState state;
  std::shared_ptr<app::ContactModule> contacts;
};

Packing make_packing(int count) {
  app::GeneratedSample g = dense_packing("log-linear", 4.0, count, 0.55, 11);
  Packing p;
  p.state.box = g.box;
  p.state.box.strain_rate = Vec3{{-1.0, 0.5, 0.5}};
  p.state.timestep = 1e-9;
  p.state.step = 1234;
  p.state.time = 5.5e-6;
  for (std::size_t i = 0; i < g.particles.size(); ++i)
    g.particles.velocity[i] = Vec3{{0.01 * static_cast<double>(i % 7), -0.02, 0.003 * static_cast<double>(i % 3)}};
  p.state.particles.copy_from_host(g.particles);
  app::ContactSettings settings;
  settings.method = "multi";
  settings.levels = 2;
  settings.skin = 2e-5;
  settings.max_overlap_ratio = 1.0;
  p.contacts = std::make_shared<app::ContactModule>(settings, paper_material(0.5, 0.3));
  p.contacts->setup(p.state);
  p.state.particles.zero_forces();
  p.contacts->compute_forces(p.state, app::ForcePass::setup);
  return p;
}

}  // namespace

TEST(Snapshot, LayoutAndContentReadBackWithTheHdf5CApi) {
  Packing packing = make_packing(400);
  {
    // A few steps, so that the contacts carry tangential springs (and some slide).
    app::Simulation sim(packing.state, IntegratorSettings{});
    sim.add_module(packing.contacts);
    sim.run(30);
    packing.state = sim.state();
  }
  packing.state.step = 1234;
  packing.state.time = 5.5e-6;
  // The stored forces of a step come from the velocities before its final half kick; the
  // records use the velocities now. The set-up pass computes forces of the state as it is.
  packing.state.particles.zero_forces();
  packing.contacts->compute_forces(packing.state, app::ForcePass::setup);
  const fs::path dir = fresh_directory("snapshot_layout");
  app::SnapshotWriter writer(dir.string(), MPI_COMM_WORLD);
  const std::string path = writer.write(packing.state, packing.contacts->forces());
  EXPECT_EQ(path, (dir / "snapshot_0000001234.h5").string());
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << "temporary left: " << entry.path();

  const HostParticles host = packing.state.particles.copy_to_host();
  const int n = static_cast<int>(host.size());
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  EXPECT_EQ(read_attribute<long long>(f, "step", H5T_NATIVE_LLONG), 1234);
  EXPECT_EQ(read_attribute<double>(f, "time", H5T_NATIVE_DOUBLE), 5.5e-6);
  EXPECT_EQ(read_attribute<long long>(f, "particles", H5T_NATIVE_LLONG), n);
  EXPECT_EQ(read_attribute<long long>(f, "format_version", H5T_NATIVE_LLONG), app::kSnapshotFormatVersion);
  {
    const hid_t a = H5Aopen(f, "units", H5P_DEFAULT);
    const hid_t type = H5Aget_type(a);
    std::string units(H5Tget_size(type), '\0');
    H5Aread(a, type, units.data());
    EXPECT_EQ(units.substr(0, 2), "SI");
    H5Tclose(type);
    H5Aclose(a);
    double lo[3], length[3], rate[3];
    for (auto [name, out] : {std::pair{"box_lo", lo}, std::pair{"box_length", length}, std::pair{"strain_rate", rate}}) {
      const hid_t b = H5Aopen(f, name, H5P_DEFAULT);
      H5Aread(b, H5T_NATIVE_DOUBLE, out);
      H5Aclose(b);
    }
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(lo[d], packing.state.box.lo[d]);
      EXPECT_EQ(length[d], packing.state.box.length[d]);
      EXPECT_EQ(rate[d], packing.state.box.strain_rate[d]);
    }
  }

  std::vector<hsize_t> dims;
  const auto id = read_dataset<long long>(f, "/particles/id", H5T_NATIVE_LLONG, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(n)}));
  const auto position = read_dataset<double>(f, "/particles/position", H5T_NATIVE_DOUBLE, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(n), 3}));
  for (const char* name : {"/particles/velocity", "/particles/angular_velocity", "/particles/force"}) {
    read_dataset<double>(f, name, H5T_NATIVE_DOUBLE, dims);
    EXPECT_EQ(dims, (std::vector<hsize_t>{hsize_t(n), 3})) << name;
  }
  const auto velocity = read_dataset<double>(f, "/particles/velocity", H5T_NATIVE_DOUBLE, dims);
  const auto force = read_dataset<double>(f, "/particles/force", H5T_NATIVE_DOUBLE, dims);
  const auto radius = read_dataset<double>(f, "/particles/radius", H5T_NATIVE_DOUBLE, dims);
  const auto level = read_dataset<int>(f, "/particles/level", H5T_NATIVE_INT, dims);
  const auto contacts = read_dataset<int>(f, "/particles/contacts", H5T_NATIVE_INT, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(n)}));
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(id[i], host.id[i]);  // one rank: its internal order
    EXPECT_EQ(radius[i], host.radius[i]);
    EXPECT_EQ(level[i], host.level[i]);
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(position[3 * i + d], host.position[i][d]);
      EXPECT_EQ(velocity[3 * i + d], host.velocity[i][d]);
      EXPECT_EQ(force[3 * i + d], host.force[i][d]);
    }
  }

  const long long m = read_attribute<long long>(f, "contacts", H5T_NATIVE_LLONG);
  EXPECT_EQ(m, packing.contacts->forces().check(packing.state.particles, packing.state.box).contacts);
  ASSERT_GT(m, n);  // dense: more contacts than particles
  const auto id_i = read_dataset<long long>(f, "/contacts/id_i", H5T_NATIVE_LLONG, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(m)}));
  const auto id_j = read_dataset<long long>(f, "/contacts/id_j", H5T_NATIVE_LLONG, dims);
  const auto normal = read_dataset<double>(f, "/contacts/normal_force", H5T_NATIVE_DOUBLE, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(m), 3}));
  const auto tangential = read_dataset<double>(f, "/contacts/tangential_force", H5T_NATIVE_DOUBLE, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(m), 3}));
  const auto branch = read_dataset<double>(f, "/contacts/branch", H5T_NATIVE_DOUBLE, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(m), 3}));
  const auto magnitude = read_dataset<double>(f, "/contacts/normal_force_magnitude", H5T_NATIVE_DOUBLE, dims);
  const auto overlap = read_dataset<double>(f, "/contacts/overlap", H5T_NATIVE_DOUBLE, dims);
  ASSERT_EQ(dims, (std::vector<hsize_t>{hsize_t(m)}));
  EXPECT_EQ(H5Fclose(f), 0);

  // Every contact's geometry from the positions; forces that sum to each particle's force.
  std::map<long long, int> index;
  for (int i = 0; i < n; ++i) index[id[i]] = i;
  std::vector<Vec3> sum(n, Vec3{{0.0, 0.0, 0.0}});
  std::vector<int> touching(n, 0);
  double force_scale = 0.0, largest_tangential = 0.0;
  for (long long k = 0; k < m; ++k) {
    const int i = index.at(id_i[k]), j = index.at(id_j[k]);
    const Vec3 xi{{position[3 * i], position[3 * i + 1], position[3 * i + 2]}};
    const Vec3 xj{{position[3 * j], position[3 * j + 1], position[3 * j + 2]}};
    const Vec3 l = packing.state.box.minimum_image(xi - xj);
    const Vec3 b{{branch[3 * k], branch[3 * k + 1], branch[3 * k + 2]}};
    const Vec3 fn{{normal[3 * k], normal[3 * k + 1], normal[3 * k + 2]}};
    const Vec3 ft{{tangential[3 * k], tangential[3 * k + 1], tangential[3 * k + 2]}};
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(b[d], l[d], 1e-15);
    EXPECT_NEAR(overlap[k], radius[i] + radius[j] - std::sqrt(norm2(l)), 1e-15);
    EXPECT_GT(overlap[k], 0.0);
    EXPECT_NEAR(magnitude[k], dot(fn, b) / std::sqrt(norm2(b)), 1e-9 * std::fabs(magnitude[k]));
    const Vec3 total = fn + ft;
    EXPECT_LE(std::fabs(dot(ft, b)), 1e-12 * std::sqrt(norm2(total) * norm2(b)));  // tangential ⟂ n
    largest_tangential = std::max(largest_tangential, std::sqrt(norm2(ft) / norm2(total)));
    sum[i] = sum[i] + total;
    sum[j] = sum[j] - total;
    touching[i] += 1;
    touching[j] += 1;
    force_scale = std::max(force_scale, std::sqrt(norm2(total)));
  }
  EXPECT_GT(largest_tangential, 0.01) << "the contacts must carry tangential forces";
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(contacts[i], touching[i]) << "particle " << id[i];
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(sum[i][d], force[3 * i + d], 1e-12 * force_scale) << id[i];
  }
  fs::remove_all(dir);
}

TEST(Snapshot, OutputModuleWritesEveryIntervalAndTheSidecarListsTheSeries) {
  Packing packing = make_packing(200);
  packing.state.step = 0;
  packing.state.time = 0.0;
  const fs::path dir = fresh_directory("snapshot_series");
  fs::create_directories(dir);
  std::ofstream(dir / "snapshot_0000000999.h5") << "left by an earlier run";  // a fresh series removes it
  auto writer = std::make_shared<app::SnapshotWriter>(dir.string(), MPI_COMM_WORLD);
  EXPECT_FALSE(fs::exists(dir / "snapshot_0000000999.h5"));
  app::Simulation sim(std::move(packing.state), IntegratorSettings{});
  sim.add_module(packing.contacts);
  sim.add_module(std::make_shared<app::SnapshotOutput>(writer, 10, packing.contacts));
  sim.setup();
  sim.run(25);
  sim.setup();  // a second stage starting on step 25: not on the interval, nothing written
  sim.run(5);
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(dir)) files.push_back(entry.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_EQ(files, (std::vector<std::string>{"polydem.xmf", "snapshot_0000000000.h5", "snapshot_0000000010.h5",
                                             "snapshot_0000000020.h5", "snapshot_0000000030.h5"}));
  ASSERT_EQ(writer->series().size(), 4u);
  EXPECT_EQ(writer->series().back().step, 30);

  std::ifstream in(dir / "polydem.xmf");
  std::stringstream text;
  text << in.rdbuf();
  const std::string xmf = text.str();
  EXPECT_NE(xmf.find("CollectionType=\"Temporal\""), std::string::npos);
  EXPECT_NE(xmf.find("snapshot_0000000030.h5:/particles/position"), std::string::npos);
  EXPECT_NE(xmf.find("snapshot_0000000030.h5:/particles/radius"), std::string::npos);
  EXPECT_NE(xmf.find("NumberOfElements=\"200\""), std::string::npos);
  std::size_t grids = 0;
  for (std::size_t at = xmf.find("GridType=\"Uniform\""); at != std::string::npos;
       at = xmf.find("GridType=\"Uniform\"", at + 1))
    ++grids;
  EXPECT_EQ(grids, 4u);

  // A continued series (restart from step 20) adopts the files and drops those it goes past.
  app::SnapshotWriter continued(dir.string(), MPI_COMM_WORLD, app::SnapshotWriter::Series::continued);
  ASSERT_EQ(continued.series().size(), 4u);
  app::SimulationState at20 = sim.state();
  at20.step = 20;
  continued.write(at20, packing.contacts->forces());
  ASSERT_EQ(continued.series().size(), 3u);
  EXPECT_EQ(continued.series().back().step, 20);
  fs::remove_all(dir);
}

TEST(Snapshot, SeriesForExternalReaders) {
  // With POLYDEM_SNAPSHOT_DIR set (CTest's snapshot_series_fixture) the series stays there for
  // tests/check_snapshot.py (h5py, xml.etree); otherwise it is written and removed.
  const char* keep = std::getenv("POLYDEM_SNAPSHOT_DIR");
  const fs::path dir = keep ? fs::path(keep) : fresh_directory("snapshot_external");
  Packing packing = make_packing(300);
  packing.state.step = 0;
  packing.state.time = 0.0;
  auto writer = std::make_shared<app::SnapshotWriter>(dir.string(), MPI_COMM_WORLD);
  app::Simulation sim(std::move(packing.state), IntegratorSettings{});
  sim.add_module(packing.contacts);
  sim.add_module(std::make_shared<app::SnapshotOutput>(writer, 10, packing.contacts));
  sim.setup();
  sim.run(20);
  EXPECT_EQ(writer->series().size(), 3u);
  if (!keep) fs::remove_all(dir);
}

TEST(Snapshot, StrainIntervalWritesAtEveryMultipleOfTheAxialStrain) {
  // The box shortens along z at a constant true strain rate, so the axial strain after step n is
  // exactly rate · n · dt: with a strain interval of 1e-4 the snapshots must fall on the first
  // step at or past each multiple, computed here from that closed form.
  Packing packing = make_packing(200);
  packing.state.step = 0;
  packing.state.time = 0.0;
  const double dt = packing.state.timestep, rate = 50.0, interval = 1e-4;
  packing.state.box.strain_rate = Vec3{{0.0, 0.0, -rate}};
  const double z0 = packing.state.box.length[2];
  const fs::path dir = fresh_directory("snapshot_strain");
  auto writer = std::make_shared<app::SnapshotWriter>(dir.string(), MPI_COMM_WORLD);
  app::Simulation sim(std::move(packing.state), IntegratorSettings{});
  sim.add_module(packing.contacts);
  const auto axial = [z0](const app::SimulationState& s) { return -std::log(s.box.length[2] / z0); };
  sim.add_module(std::make_shared<app::SnapshotOutput>(writer, 0, packing.contacts, axial, interval));
  sim.setup();
  const int steps = static_cast<int>(std::ceil(3.5 * interval / (rate * dt)));
  sim.run(steps);
  std::vector<std::int64_t> expected{0};
  for (int k = 1; k <= 3; ++k) expected.push_back(static_cast<std::int64_t>(std::ceil(k * interval / (rate * dt) - 1e-6)));
  std::vector<std::int64_t> written;
  for (const auto& info : writer->series()) written.push_back(info.step);
  // The closed-form step may differ by one from the deformed box's rounding at a boundary.
  ASSERT_EQ(written.size(), expected.size());
  for (std::size_t k = 0; k < written.size(); ++k) EXPECT_NEAR(written[k], expected[k], 1) << "snapshot " << k;
}
