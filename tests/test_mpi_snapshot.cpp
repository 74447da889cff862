// Under mpirun -np 2: the collective snapshot write. Each rank holds a different subset of one
// sample; the file holds all of them, rank 0's rows first, each rank's in its own order, and the
// contacts of every rank.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <unistd.h>

#include <filesystem>

#include "run/contact_module.hpp"
#include "io/hdf5_snapshot.hpp"
#include "contact_test_rig.hpp"
#include "packing_fixture.hpp"

using namespace polydem;
using namespace polydem::testing;
namespace fs = std::filesystem;

namespace {
template <class T>
std::vector<T> read_all(hid_t file, const char* name, hid_t type, std::size_t per_row) {
  const hid_t d = H5Dopen2(file, name, H5P_DEFAULT);
  const hid_t space = H5Dget_space(d);
  std::vector<T> out(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  EXPECT_EQ(out.size() % per_row, 0u);
  if (!out.empty()) H5Dread(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
  H5Sclose(space);
  H5Dclose(d);
  return out;
}
}  // namespace

TEST(MpiSnapshot, EveryRankWritesItsRowsIntoOneFileInRankOrder) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  // The same sample on every rank; rank r keeps the particles of index ≡ r (mod ranks), and a
  // different count on each (rank 0 also drops its last few) so the offsets are not trivial.
  const app::GeneratedSample g = dense_packing("linear", 3.0, 600, 0.5, 3);
  HostParticles mine;
  for (std::size_t i = 0; i < g.particles.size(); ++i)
    if (static_cast<int>(i % ranks) == rank && !(rank == 0 && i >= 570)) {
      mine.id.push_back(g.particles.id[i]);
      mine.position.push_back(g.particles.position[i]);
      mine.velocity.push_back(Vec3{{0.0, 0.0, 0.0}});
      mine.angular_velocity.push_back(Vec3{{0.0, 0.0, 0.0}});
      mine.force.push_back(Vec3{{0.0, 0.0, 0.0}});
      mine.torque.push_back(Vec3{{0.0, 0.0, 0.0}});
      mine.radius.push_back(g.particles.radius[i]);
      mine.mass.push_back(g.particles.mass[i]);
      mine.inertia.push_back(g.particles.inertia[i]);
      mine.level.push_back(0);
      mine.flags.push_back(0);
    }
  app::SimulationState state;
  state.box = g.box;
  state.timestep = 1e-9;
  state.step = 77;
  state.particles.copy_from_host(mine);
  app::ContactSettings settings;
  settings.method = "bin";
  settings.skin = 1e-5;
  settings.max_overlap_ratio = 1.0;
  app::ContactModule contacts(settings, paper_material(0.5, 0.3));
  contacts.setup(state);
  contacts.compute_forces(state, app::ForcePass::setup);
  const HostParticles local = state.particles.copy_to_host();  // after the locality sort
  const int local_contacts = contacts.forces().check(state.particles, state.box).contacts;

  long long pid = ::getpid();
  MPI_Bcast(&pid, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
  const fs::path dir = fs::temp_directory_path() / ("polydem_mpi_snapshot_" + std::to_string(pid));
  app::SnapshotWriter writer(dir.string(), MPI_COMM_WORLD);
  const std::string path = writer.write(state, contacts.forces());

  // Expected file content: every rank's ids in rank order (gathered here, in the test only).
  const int n = static_cast<int>(local.size());
  std::vector<int> counts(ranks), displs(ranks, 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 1; r < ranks; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  const int total = displs[ranks - 1] + counts[ranks - 1];
  std::vector<long long> all_ids(total), local_ids(local.id.begin(), local.id.end());
  MPI_Allgatherv(local_ids.data(), n, MPI_LONG_LONG, all_ids.data(), counts.data(), displs.data(), MPI_LONG_LONG,
                 MPI_COMM_WORLD);
  std::vector<double> all_x(3 * total), local_x(3 * n);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) local_x[3 * i + d] = local.position[i][d];
  std::vector<int> counts3(ranks), displs3(ranks);
  for (int r = 0; r < ranks; ++r) {
    counts3[r] = 3 * counts[r];
    displs3[r] = 3 * displs[r];
  }
  MPI_Allgatherv(local_x.data(), 3 * n, MPI_DOUBLE, all_x.data(), counts3.data(), displs3.data(), MPI_DOUBLE,
                 MPI_COMM_WORLD);
  int contacts_total = 0;
  MPI_Allreduce(&local_contacts, &contacts_total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_EQ(ranks, 2) << "run under mpirun -np 2";
  EXPECT_NE(counts.front(), counts.back());

  if (rank == 0) {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const auto id = read_all<long long>(f, "/particles/id", H5T_NATIVE_LLONG, 1);
    const auto x = read_all<double>(f, "/particles/position", H5T_NATIVE_DOUBLE, 3);
    const auto id_i = read_all<long long>(f, "/contacts/id_i", H5T_NATIVE_LLONG, 1);
    const auto branch = read_all<double>(f, "/contacts/branch", H5T_NATIVE_DOUBLE, 3);
    H5Fclose(f);
    EXPECT_EQ(id, all_ids);
    EXPECT_EQ(x, all_x);
    EXPECT_EQ(static_cast<int>(id_i.size()), contacts_total);
    EXPECT_EQ(static_cast<int>(branch.size()), 3 * contacts_total);
    EXPECT_GT(contacts_total, 0);
    EXPECT_TRUE(fs::exists(dir / "polydem.xmf"));
    fs::remove_all(dir);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}
