// Domain decomposition (comm/): the same physics on 1, 2, 3 and 4 ranks (3: two different
// neighbours along x, the exchange's two-message path). Run under mpirun with
// each of those rank counts; every check compares the distributed run with an independent
// reference: the single-process code path (all particles in this process, no exchange at all)
// or a closed-form value.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <random>

#include "run/contact_module.hpp"
#include "run/rank_reduce.hpp"
#include "analysis/thermo.hpp"
#include "comm/decomposition.hpp"
#include "comm/distribute.hpp"
#include "comm/ghost_exchange.hpp"
#include "contact_test_rig.hpp"
#include "io/checkpoint.hpp"
#include "io/checkpoint_distribute.hpp"
#include "io/checkpoint_writer.hpp"
#include "packing_fixture.hpp"
#include "physics/material.hpp"

using namespace polydem;
using namespace polydem::testing;

namespace {

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}


struct TestRun {
  std::unique_ptr<app::Simulation> simulation;
  std::shared_ptr<app::ContactModule> contacts;
  std::shared_ptr<comm::GhostExchange> exchange;
};

//! `distributed`: this rank's part with a ghost exchange over MPI_COMM_WORLD; otherwise the
//! single-process reference holding every particle.
TestRun make_run(const HostParticles& all, const PeriodicBox& box, double dt, double skin, bool distributed,
             comm::HaloMode halo = comm::HaloMode::multi, physics::HertzMindlinParams params = paper_material(0.5, 0.5)) {
  TestRun run;
  app::SimulationState state;
  state.box = box;
  state.timestep = dt;
  app::ContactSettings settings;
  settings.skin = skin;
  // The affinely compressed cloud starts with a few spheres deep inside larger ones: the safety
  // stop is not what these tests are about.
  settings.max_overlap_ratio = 1e6;
  settings.halo = halo;
  run.contacts = std::make_shared<app::ContactModule>(settings, params);
  if (distributed) {
    comm::Decomposition dec(MPI_COMM_WORLD, {{0, 0, 0}}, box);
    state.particles.copy_from_host(comm::owned_part(all, box, dec));
    state.comm = MPI_COMM_WORLD;
    run.exchange = std::make_shared<comm::GhostExchange>(dec);
    run.contacts->set_exchange(run.exchange);
  } else {
    state.particles.copy_from_host(all);
  }
  run.simulation = std::make_unique<app::Simulation>(std::move(state), IntegratorSettings{});
  run.simulation->add_module(run.contacts);
  return run;
}

//! Per-particle force and torque by global id, owned particles only.
std::map<GlobalId, std::array<double, 6>> loads_by_id(const Particles& p) {
  const HostParticles h = p.copy_to_host();
  std::map<GlobalId, std::array<double, 6>> out;
  for (std::size_t i = 0; i < h.size(); ++i)
    out[h.id[i]] = {h.force[i][0], h.force[i][1], h.force[i][2], h.torque[i][0], h.torque[i][1], h.torque[i][2]};
  return out;
}

//! Contacts (δ > 0) of this rank as sorted (smaller id, larger id) pairs.
std::vector<std::pair<GlobalId, GlobalId>> contact_pairs(const app::ContactModule& contacts,
                                                         const app::SimulationState& state) {
  const physics::ContactRecords r = contacts.forces().contact_records(state.particles, state.box);
  auto ids = Kokkos::create_mirror_view_and_copy(HostSpace(), state.particles.id);
  auto i = Kokkos::create_mirror_view_and_copy(HostSpace(), r.i);
  auto j = Kokkos::create_mirror_view_and_copy(HostSpace(), r.j);
  std::vector<std::pair<GlobalId, GlobalId>> out;
  for (int k = 0; k < r.count; ++k) {
    const GlobalId a = ids(i(k)), b = ids(j(k));
    out.emplace_back(std::min(a, b), std::max(a, b));
  }
  std::sort(out.begin(), out.end());
  return out;
}

//! Every rank's pairs, on every rank (test-sized data only).
std::vector<std::pair<GlobalId, GlobalId>> all_pairs(const std::vector<std::pair<GlobalId, GlobalId>>& mine) {
  std::vector<long long> flat;
  for (const auto& p : mine) {
    flat.push_back(p.first);
    flat.push_back(p.second);
  }
  int n = static_cast<int>(flat.size());
  std::vector<int> counts(static_cast<std::size_t>(world_size())), displs(counts.size());
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  int total = 0;
  for (std::size_t r = 0; r < counts.size(); ++r) {
    displs[r] = total;
    total += counts[r];
  }
  std::vector<long long> everything(static_cast<std::size_t>(total));
  MPI_Allgatherv(flat.data(), n, MPI_LONG_LONG, everything.data(), counts.data(), displs.data(), MPI_LONG_LONG,
                 MPI_COMM_WORLD);
  std::vector<std::pair<GlobalId, GlobalId>> out;
  for (std::size_t k = 0; k < everything.size(); k += 2) out.emplace_back(everything[k], everything[k + 1]);
  std::sort(out.begin(), out.end());
  return out;
}

//! The ratio-10 dense packing of these tests: log-linear PSD, solid fraction 0.5 (an affinely
//! compressed random cloud: overlaps everywhere, some deep), random velocities and spins so that
//! particles cross subdomains in a short run. The time step is a fifth of the automatic one,
//! which assumes overlaps of 1e-3 d: the deepest start overlaps are far stiffer.
struct Packing {
  app::GeneratedSample sample;
  double dt = 0.0, skin = 0.0;
};
Packing ratio10_packing() {
  Packing p;
  p.sample = dense_packing("log-linear", 10.0, 4000, 0.5, 17);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (std::size_t i = 0; i < p.sample.particles.size(); ++i) {
    p.sample.particles.velocity[i] = Vec3{{10.0 * n01(rng), 10.0 * n01(rng), 10.0 * n01(rng)}};
    p.sample.particles.angular_velocity[i] = Vec3{{1e4 * n01(rng), 1e4 * n01(rng), 1e4 * n01(rng)}};
  }
  const auto& r = p.sample.particles.radius;
  const double r_min = *std::min_element(r.begin(), r.end()), r_max = *std::max_element(r.begin(), r.end());
  p.dt = 0.2 * physics::automatic_timestep(physics::ElasticMaterial{29e9, 0.2}, sphere_mass(r_min, 2650.0), r_max);
  p.skin = 0.4 * r_min;
  return p;
}

}  // namespace

TEST(Domain, StepZeroContactsAndForcesEqualTheSingleProcessOnes) {
  const Packing packing = ratio10_packing();
  const PeriodicBox& box = packing.sample.box;
  TestRun reference = make_run(packing.sample.particles, box, packing.dt, packing.skin, false);
  reference.simulation->setup();
  const auto expected_pairs = contact_pairs(*reference.contacts, reference.simulation->state());
  const auto expected = loads_by_id(reference.simulation->state().particles);
  ASSERT_GT(expected_pairs.size(), 1000u);

  for (const comm::HaloMode halo : {comm::HaloMode::multi, comm::HaloMode::single}) {
    TestRun run = make_run(packing.sample.particles, box, packing.dt, packing.skin, true, halo);
    run.simulation->setup();
    const app::SimulationState& s = run.simulation->state();
    if (world_size() > 1) EXPECT_GT(s.particles.ghosts(), 0);
    // The contact set: every pair stored exactly once over all ranks, the same pairs as one process.
    EXPECT_EQ(all_pairs(contact_pairs(*run.contacts, s)), expected_pairs);
    // Forces and torques of every owned particle.
    const auto got = loads_by_id(s.particles);
    double worst = 0.0;
    for (const auto& [id, load] : got) {
      const auto& want = expected.at(id);
      const double scale = std::max(std::hypot(want[0], want[1], want[2]), 1e-30);
      const double torque_scale = std::max(std::hypot(want[3], want[4], want[5]), 1e-30);
      for (int c = 0; c < 3; ++c) {
        worst = std::max(worst, std::fabs(load[c] - want[c]) / scale);
        worst = std::max(worst, std::fabs(load[3 + c] - want[3 + c]) / torque_scale);
      }
    }
    EXPECT_LT(app::max_over_ranks(MPI_COMM_WORLD, worst), 1e-12);
    int owned = s.particles.size(), total = 0;
    MPI_Allreduce(&owned, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_EQ(total, static_cast<int>(packing.sample.particles.size()));
  }
}

TEST(Domain, HostStagedMessagesGiveTheDirectOnesBits) {
  // A device build without gpu_aware hands MPI host copies of its device-packed buffers; forced
  // here on host memory, that path must give the direct path's bits through migrations, border
  // rebuilds, forward and reverse communication.
  const Packing packing = ratio10_packing();
  constexpr int kSteps = 200;
  std::map<GlobalId, std::array<double, 9>> final_state[2];
  for (const bool staged : {false, true}) {
    TestRun run = make_run(packing.sample.particles, packing.sample.box, packing.dt, packing.skin, true);
    if (staged) run.exchange->force_host_staging();
    run.simulation->setup();
    ASSERT_EQ(run.simulation->run(kSteps), kSteps);
    const comm::ExchangeStats& stats = run.exchange->stats();
    if (world_size() > 1) {
      EXPECT_GT(stats.migrations, 1);
      EXPECT_EQ(stats.staged_messages > 0, staged);
    }
    const HostParticles h = run.simulation->state().particles.copy_to_host();
    for (std::size_t i = 0; i < h.size(); ++i) {
      auto& row = final_state[staged][h.id[i]];
      for (int d = 0; d < 3; ++d) {
        row[d] = h.position[i][d];
        row[3 + d] = h.velocity[i][d];
        row[6 + d] = h.angular_velocity[i][d];
      }
    }
  }
  ASSERT_EQ(final_state[0].size(), final_state[1].size());
  int differing = 0;
  for (const auto& [id, row] : final_state[0])
    differing += std::memcmp(row.data(), final_state[1].at(id).data(), sizeof(row)) != 0;
  EXPECT_EQ(app::max_over_ranks(MPI_COMM_WORLD, static_cast<double>(differing)), 0.0);
}

TEST(Domain, PerStepMessagesAndBytesAreTheGhostsTheyCarry) {
  // The comm split of the timing report (driver's `comm:` line) counts, per forward and reverse
  // exchange, one message per stage and the values of the particles it carries: 9 doubles for
  // each particle sent forward, 6 for each ghost sent back. Checked against the ghost counts and
  // send lists the exchange reports, and the split's seconds against the calls' wall time.
  const Packing packing = ratio10_packing();
  TestRun run = make_run(packing.sample.particles, packing.sample.box, packing.dt, packing.skin, true);
  run.simulation->setup();
  Particles& particles = run.simulation->state().particles;
  const comm::ExchangeStats before = run.exchange->stats();
  constexpr int kCalls = 7;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < kCalls; ++k) {
    run.exchange->forward(particles);
    run.exchange->reverse_forces(particles);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const comm::ExchangeStats& after = run.exchange->stats();
  const long long stages = after.stages, ghosts = particles.ghosts();
  if (world_size() > 1) {
    EXPECT_GT(stages, 0);
    EXPECT_GT(ghosts, 0);
  }
  EXPECT_EQ(after.step_messages - before.step_messages, 2LL * kCalls * stages);
  EXPECT_EQ(after.step_bytes - before.step_bytes, kCalls * (after.forward_bytes + 8LL * 6 * ghosts));
  EXPECT_EQ(after.forward_bytes % (8 * 9), 0);
  const double split = (after.pack_seconds - before.pack_seconds) + (after.transfer_seconds - before.transfer_seconds) +
                       (after.unpack_seconds - before.unpack_seconds);
  EXPECT_GE(split, 0.0);
  EXPECT_LE(split, wall);
  if (world_size() > 1) EXPECT_GT(after.transfer_seconds - before.transfer_seconds, 0.0);
}

namespace {
//! Checks after every step that each global id of the sample is owned by exactly one rank and
//! that no other id exists.
class IdSetCheck : public app::StepModule {
 public:
  explicit IdSetCheck(const std::vector<GlobalId>& ids)
      : expected_(static_cast<std::size_t>(*std::max_element(ids.begin(), ids.end()) + 2), 0) {
    for (GlobalId id : ids) expected_[static_cast<std::size_t>(id)] = 1;
  }
  std::string name() const override { return "id_set_check"; }
  void end_of_step(app::SimulationState& state) override {
    std::vector<int> owners(expected_.size(), 0);
    auto ids = Kokkos::create_mirror_view_and_copy(HostSpace(), state.particles.id);
    for (int i = 0; i < state.particles.size(); ++i) {
      const GlobalId id = ids(i);
      owners[id >= 0 && id + 1 < static_cast<GlobalId>(owners.size()) ? id : owners.size() - 1] += 1;
    }
    MPI_Allreduce(MPI_IN_PLACE, owners.data(), static_cast<int>(owners.size()), MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    if (owners != expected_) ++bad_steps_;
  }
  int bad() const { return bad_steps_; }

 private:
  std::vector<int> expected_;  //!< 1 per sample id; the last entry counts ids out of range
  int bad_steps_ = 0;
};

double stress_trace_part(const app::ContactModule& contacts, const app::SimulationState& s, int a, int b) {
  const physics::ContactSums sums = contacts.contact_sums(s);
  return 0.5 * (sums.force_branch[a][b] + sums.force_branch[b][a]) / s.box.volume();
}
}  // namespace

TEST(Domain, ThousandDenseStepsKeepIdsMomentumAndStress) {
  const Packing packing = ratio10_packing();
  const PeriodicBox& box = packing.sample.box;
  constexpr int kSteps = 1000;

  TestRun run = make_run(packing.sample.particles, box, packing.dt, packing.skin, true);
  auto ids = std::make_shared<IdSetCheck>(packing.sample.particles.id);
  run.simulation->add_module(ids);
  run.simulation->setup();
  const Vec3 p0 = app::compute_thermo(run.simulation->state().particles, MPI_COMM_WORLD).momentum;
  double momentum_scale = 0.0;  // Σ m |v|: what round-off in the momentum is relative to
  {
    const HostParticles& h = packing.sample.particles;
    for (std::size_t i = 0; i < h.size(); ++i) momentum_scale += h.mass[i] * std::sqrt(norm2(h.velocity[i]));
  }
  ASSERT_EQ(run.simulation->run(kSteps), kSteps);
  EXPECT_EQ(ids->bad(), 0) << "steps on which some id was lost or duplicated";
  const app::SimulationState& s = run.simulation->state();
  const Vec3 p1 = app::compute_thermo(s.particles, MPI_COMM_WORLD).momentum;
  for (int d = 0; d < 3; ++d) EXPECT_LT(std::fabs(p1[d] - p0[d]), 1e-12 * momentum_scale) << "axis " << d;
  EXPECT_GT(run.contacts->rebuilds(), 3);
  if (world_size() > 1) EXPECT_GT(run.exchange->stats().migrations, 3);

  // Stress against the single-process run of the same steps. Pair forces are the same bits on
  // every rank count (ghosts carry their owners' exact positions); the runs differ only by the
  // order of the per-particle force sums (round-off, 1e-16 relative), which the dynamics of a
  // dense packing amplify. Measured after 1000 steps: 0 (1 rank), 1.0e-15 (2), 1.9e-15 (4) of p.
  // The bound leaves five decades for that amplification; one missing or doubled pair or ghost
  // changes the stress by about 1 / (contacts) ~ 1e-4 of p.
  TestRun reference = make_run(packing.sample.particles, box, packing.dt, packing.skin, false);
  reference.simulation->setup();
  reference.simulation->run(kSteps);
  const app::SimulationState& r = reference.simulation->state();
  const double p_ref = (stress_trace_part(*reference.contacts, r, 0, 0) + stress_trace_part(*reference.contacts, r, 1, 1) +
                        stress_trace_part(*reference.contacts, r, 2, 2)) / 3.0;
  ASSERT_GT(p_ref, 0.0);
  double worst = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      worst = std::max(worst, std::fabs(stress_trace_part(*run.contacts, s, a, b) -
                                        stress_trace_part(*reference.contacts, r, a, b)) / p_ref);
  if (world_rank() == 0) std::printf("stress difference after %d steps: %.3g of p\n", kSteps, worst);
  EXPECT_LT(worst, 1e-10);
}

TEST(Domain, ContactHistorySurvivesItsPairCrossingASubdomainBoundary) {
  // Two equal spheres in contact along x, both moved at prescribed velocities (frozen): they
  // drift together along +x across the subdomain boundaries while B slides past A along y at
  // dv. Elastic Mindlin history then is the relative tangential displacement dv t (to 1e-7:
  // the normal turns by dv t / 2r, and the history is kept in the tangent plane), and equal to
  // the single-process run's to round-off. A history reset at a migration or at a change of the
  // storing rank would lose all that came before it.
  const double r = 1e-3, overlap = 1e-5, v = 0.5, dv = 2e-4, dt = 1e-6;
  constexpr int kSteps = 3000;
  PeriodicBox box;
  box.length = Vec3{{10e-3, 10e-3, 10e-3}};
  // Sphere 0 starts 0.6 mm below the first subdomain boundary along x, whatever the grid, with
  // sphere 1 beyond it: the pair first straddles the boundary, then its carrier (sphere 0) crosses.
  const int px = comm::automatic_grid(world_size(), box)[0];
  const double x0 = (px > 1 ? box.length[0] / px : 5e-3) - 0.6e-3;
  HostParticles h;
  h.add_sphere(0, Vec3{{x0, 5e-3, 5e-3}}, r, 2650.0);
  h.add_sphere(1, Vec3{{x0 + 2 * r - overlap, 5e-3, 5e-3}}, r, 2650.0);
  h.velocity[0] = Vec3{{v, 0.0, 0.0}};
  h.velocity[1] = Vec3{{v, dv, 0.0}};
  h.flags[0] = h.flags[1] = particle_flag::frozen;
  TestRun run = make_run(h, box, dt, 0.1 * r, true, comm::HaloMode::multi, paper_material(0.5, 0.8));
  TestRun reference = make_run(h, box, dt, 0.1 * r, false, comm::HaloMode::multi, paper_material(0.5, 0.8));
  run.simulation->setup();
  reference.simulation->setup();
  int crossings = 0, last_owner = -1;
  for (int chunk = 0; chunk < 30; ++chunk) {
    run.simulation->run(kSteps / 30);
    reference.simulation->run(kSteps / 30);
    const PairRecords expected_records =
        reference.contacts->forces().history_records(reference.simulation->state().particles);
    ASSERT_EQ(expected_records.count, 1);
    auto expected_value = Kokkos::create_mirror_view_and_copy(HostSpace(), expected_records.value);
    // Who holds sphere 0 now, and the history of the pair wherever it is stored.
    const app::SimulationState& s = run.simulation->state();
    const HostParticles mine = s.particles.copy_to_host();
    int owner = -1;
    for (std::size_t i = 0; i < mine.size(); ++i)
      if (mine.id[i] == 0) owner = world_rank();
    owner = static_cast<int>(app::max_over_ranks(MPI_COMM_WORLD, owner));
    if (last_owner >= 0 && owner != last_owner) ++crossings;
    last_owner = owner;
    const PairRecords records = run.contacts->forces().history_records(s.particles);
    struct {
      double value[3] = {0.0, 0.0, 0.0};
      double count = 0.0;
    } held;
    auto value = Kokkos::create_mirror_view_and_copy(HostSpace(), records.value);
    for (int k = 0; k < records.count; ++k) {
      for (int d = 0; d < 3; ++d) held.value[d] += value(k, d);
      held.count += 1.0;
    }
    app::sum_over_ranks(MPI_COMM_WORLD, held);
    ASSERT_EQ(held.count, 1.0) << "the pair's history is stored exactly once";
    const double expected = dv * dt * kSteps / 30 * (chunk + 1);
    EXPECT_NEAR(std::fabs(held.value[1]), expected, 1e-7 * expected) << "after chunk " << chunk;
    EXPECT_NEAR(held.value[0], 0.0, 1e-3 * expected);
    EXPECT_NEAR(held.value[2], 0.0, 1e-3 * expected);
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(held.value[d], expected_value(0, d), 1e-12 * expected) << "axis " << d;
  }
  // 1.5 mm of drift: across the boundary 0.6 mm ahead.
  if (run.exchange->decomposition().grid()[0] > 1) EXPECT_GE(crossings, 1);
}

// final.data's gather: every rank's particles on rank 0, by global id, every field with its
// particle. Reference: the particles themselves, dealt out by a rule that scatters the ids over
// the ranks and against their order (rank r holds ids r, r + R, ...; each rank in descending id).
TEST(Domain, GatherByIdGivesEveryParticleOnceInIdOrderWithItsFields) {
  const int rank = world_rank(), ranks = world_size();
  const int n = 1000;
  HostParticles mine;
  for (int k = n - 1; k >= 0; --k) {
    if (k % ranks != rank) continue;
    const double x = 1e-3 * k;
    mine.add_sphere(1000 + 7 * k, Vec3{{x, 2 * x, 3 * x}}, 1e-4 * (1 + k % 5), 2650.0);
    mine.velocity.back() = Vec3{{-x, 0.5 * x, 0.25}};
    mine.level.back() = k % 3;
    mine.flags.back() = k % 2;
  }
  Particles owned;
  owned.copy_from_host(mine);
  const HostParticles all = comm::gather_particles(owned, MPI_COMM_WORLD, true);
  if (rank != 0) {
    EXPECT_EQ(all.size(), 0u);
    return;
  }
  ASSERT_EQ(all.size(), static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    const double x = 1e-3 * k;
    ASSERT_EQ(all.id[i], 1000 + 7 * k);
    EXPECT_EQ(all.position[i][1], 2 * x);
    EXPECT_EQ(all.velocity[i][0], -x);
    EXPECT_EQ(all.radius[i], 1e-4 * (1 + k % 5));
    EXPECT_EQ(all.level[i], k % 3);
    EXPECT_EQ(all.flags[i], k % 2);
    EXPECT_DOUBLE_EQ(all.mass[i], 2650.0 * 4.0 / 3.0 * M_PI * std::pow(all.radius[i], 3));
  }
}

// The checkpoint writer streams every rank's rows to rank 0 block by block (no gathered copy).
// Reference: the live state itself, gathered by id (the gather tested above), each rank's own
// pair records and /rank_local run sizes. The file written in blocks of 7 rows (every array
// crosses block and rank boundaries) holds the same data as one written in blocks of 1e9 rows,
// and both pass the loader's content checksum.
TEST(Domain, CheckpointStreamedFromEveryRankHoldsEveryParticleRecordAndRankRun) {
  const int rank = world_rank(), ranks = world_size();
  const Packing p = ratio10_packing();
  TestRun run = make_run(p.sample.particles, p.sample.box, p.dt, p.skin, true);
  run.simulation->run(30);  // contacts with a tangential history
  const app::SimulationState& state = run.simulation->state();
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("polydem_mpi_checkpoint_" + std::to_string(ranks));
  if (rank == 0) std::filesystem::remove_all(dir);
  MPI_Barrier(MPI_COMM_WORLD);
  std::vector<std::string> paths;
  for (std::int64_t block : {std::int64_t{7}, std::int64_t{1} << 30}) {
    const std::int64_t before = app::set_checkpoint_block_rows(block);
    app::CheckpointWriter writer((dir / std::to_string(block)).string(), 1, MPI_COMM_WORLD);
    paths.push_back(writer.write(state, *run.contacts));
    app::set_checkpoint_block_rows(before);
  }

  // What each rank holds, collected here (test-sized data).
  const HostParticles live = comm::gather_particles(state.particles, MPI_COMM_WORLD, true);
  std::vector<GlobalId> carrier, partner;
  std::vector<double> value;
  app::capture_history_records(state, *run.contacts, carrier, partner, value);
  std::vector<std::int64_t> ints;
  std::vector<double> reals;
  app::capture_rank_local(*run.contacts, ints, reals);
  const long long mine[4] = {static_cast<long long>(state.particles.size()), static_cast<long long>(carrier.size()),
                             static_cast<long long>(ints.size()), static_cast<long long>(reals.size())};
  std::vector<long long> each(4 * static_cast<std::size_t>(ranks));
  MPI_Allgather(mine, 4, MPI_LONG_LONG, each.data(), 4, MPI_LONG_LONG, MPI_COMM_WORLD);
  std::vector<std::pair<GlobalId, GlobalId>> my_pairs;
  for (std::size_t k = 0; k < carrier.size(); ++k) my_pairs.emplace_back(carrier[k], partner[k]);
  std::sort(my_pairs.begin(), my_pairs.end());
  const std::vector<std::pair<GlobalId, GlobalId>> pairs = all_pairs(my_pairs);
  if (rank != 0) return;

  std::vector<app::Checkpoint> loaded;
  for (const std::string& path : paths) loaded.push_back(app::load_checkpoint(path));  // checksum checked
  for (const app::Checkpoint& c : loaded) {
    ASSERT_EQ(c.rank_counts.size(), static_cast<std::size_t>(ranks));
    std::int64_t records = 0;
    for (int r = 0; r < ranks; ++r) {
      EXPECT_EQ(c.rank_counts[static_cast<std::size_t>(r)], each[4 * static_cast<std::size_t>(r)]);
      records += each[4 * static_cast<std::size_t>(r) + 1];
    }
    // Records and rank runs of every rank, rank by rank.
    ASSERT_EQ(static_cast<std::int64_t>(c.record_carrier.size()), records);
    std::vector<std::pair<GlobalId, GlobalId>> stored;
    for (std::size_t k = 0; k < c.record_carrier.size(); ++k) stored.emplace_back(c.record_carrier[k], c.record_partner[k]);
    std::sort(stored.begin(), stored.end());
    EXPECT_EQ(stored, pairs);
    ASSERT_EQ(c.record_rank_counts.size(), static_cast<std::size_t>(ranks));
    for (int r = 0; r < ranks; ++r)
      EXPECT_EQ(c.record_rank_counts[static_cast<std::size_t>(r)], each[4 * static_cast<std::size_t>(r) + 1]);
    if (ranks > 1) {
      ASSERT_EQ(c.local_sizes.size(), 2 * static_cast<std::size_t>(ranks));
      for (int r = 0; r < ranks; ++r) {
        EXPECT_EQ(c.local_sizes[2 * static_cast<std::size_t>(r)], each[4 * static_cast<std::size_t>(r) + 2]);
        EXPECT_EQ(c.local_sizes[2 * static_cast<std::size_t>(r) + 1], each[4 * static_cast<std::size_t>(r) + 3]);
      }
    }
    // Every particle once, with its fields.
    const auto same3 = [](const Vec3& x, const Vec3& y) { return x[0] == y[0] && x[1] == y[1] && x[2] == y[2]; };
    HostParticles h = c.state.particles.copy_to_host();
    ASSERT_EQ(h.size(), live.size());
    std::vector<std::size_t> order(h.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return h.id[a] < h.id[b]; });
    for (std::size_t k = 0; k < order.size(); ++k) {
      const std::size_t i = order[k];
      ASSERT_EQ(h.id[i], live.id[k]);
      EXPECT_TRUE(same3(h.position[i], live.position[k])) << "position of id " << h.id[i];
      EXPECT_TRUE(same3(h.velocity[i], live.velocity[k])) << "velocity of id " << h.id[i];
      EXPECT_TRUE(same3(h.angular_velocity[i], live.angular_velocity[k])) << "angular_velocity of id " << h.id[i];
      EXPECT_TRUE(same3(h.force[i], live.force[k])) << "force of id " << h.id[i];
      EXPECT_TRUE(same3(h.torque[i], live.torque[k])) << "torque of id " << h.id[i];
      EXPECT_EQ(h.radius[i], live.radius[k]);
      EXPECT_EQ(h.level[i], live.level[k]);
    }
  }
  // The two block sizes: the same rows in the same order.
  const HostParticles a = loaded[0].state.particles.copy_to_host(), b = loaded[1].state.particles.copy_to_host();
  EXPECT_EQ(a.id, b.id);
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    EXPECT_TRUE(a.position[i][0] == b.position[i][0] && a.position[i][1] == b.position[i][1] &&
                a.position[i][2] == b.position[i][2]);
  EXPECT_EQ(loaded[0].record_value, loaded[1].record_value);
  EXPECT_EQ(loaded[0].local_ints, loaded[1].local_ints);
  EXPECT_EQ(loaded[0].local_reals, loaded[1].local_reals);
  std::filesystem::remove_all(dir);
}

// Format 5 stores the tangential history once, as pair records that name their slot in the
// writing rank's list. Read back on the writer's decomposition, every rank gets its own list and
// each slot's history back, equal to the live run's (bitwise where non-zero), without a rebuild.
TEST(Domain, ARestartOnTheWritersDecompositionPutsEachRanksHistoryBackInItsSlots) {
  const int rank = world_rank(), ranks = world_size();
  const Packing p = ratio10_packing();
  TestRun run = make_run(p.sample.particles, p.sample.box, p.dt, p.skin, true);
  run.simulation->run(30);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("polydem_mpi_history_" + std::to_string(ranks));
  if (rank == 0) std::filesystem::remove_all(dir);
  MPI_Barrier(MPI_COMM_WORLD);
  app::CheckpointWriter writer(dir.string(), 1, MPI_COMM_WORLD);
  const std::string path = writer.write(run.simulation->state(), *run.contacts);

  std::optional<app::Checkpoint> loaded;
  if (rank == 0) loaded.emplace(app::load_checkpoint(path));
  comm::Decomposition dec(MPI_COMM_WORLD, {{0, 0, 0}}, p.sample.box);
  const app::Checkpoint c = ranks == 1 ? std::move(*loaded) : app::distribute_checkpoint(loaded ? &*loaded : nullptr, dec);
  ASSERT_TRUE(c.has_list());
  const neighbor::NeighborList& list = run.contacts->forces().list();
  ASSERT_EQ(c.list.count, list.count);
  ASSERT_EQ(c.list.pairs(), list.pairs());
  const auto live = Kokkos::create_mirror_view_and_copy(HostSpace(), run.contacts->forces().tangential_history());
  const auto back = Kokkos::create_mirror_view_and_copy(HostSpace(), c.tangential_history);
  const auto live_neighbors = Kokkos::create_mirror_view_and_copy(HostSpace(), list.neighbors);
  const auto back_neighbors = Kokkos::create_mirror_view_and_copy(HostSpace(), c.list.neighbors);
  ASSERT_EQ(back.extent(0), live.extent(0));
  long long differing = 0, nonzero = 0;
  for (std::size_t s = 0; s < live.extent(0); ++s) {
    differing += back_neighbors(s) != live_neighbors(s);
    nonzero += live(s, 0) != 0.0 || live(s, 1) != 0.0 || live(s, 2) != 0.0;
    for (int d = 0; d < 3; ++d) differing += !(back(s, d) == live(s, d));
  }
  EXPECT_EQ(differing, 0) << "rank " << rank;
  long long total = 0;
  MPI_Allreduce(&nonzero, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  EXPECT_GT(total, 100) << "too few contacts with a history";
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank == 0) std::filesystem::remove_all(dir);
}

TEST(Domain, BadDecompositionRequestsFailOnEveryRankWithAClearMessage) {
  PeriodicBox box;
  box.length = Vec3{{4e-3, 4e-3, 4e-3}};
  const int ranks = world_size();
  // A grid whose product is not the rank count.
  try {
    comm::Decomposition dec(MPI_COMM_WORLD, {{ranks + 1, 1, 1}}, box);
    ADD_FAILURE() << "a grid of " << ranks + 1 << " subdomains on " << ranks << " ranks was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("[domain] grid"), std::string::npos) << e.what();
  }
  // Subdomains thinner than the largest halo: every rank throws at the first rebuild. Two
  // subdomains along an axis are never too thin (the box holds two halos for the minimum image),
  // so this needs at least 3 along one.
  if (ranks < 3) return;
  box.length = Vec3{{2e-3 * ranks, 5e-3, 5e-3}};  // subdomains 2 mm thick, halo 2 r + skin = 2.1 mm
  HostParticles h;
  h.add_sphere(0, Vec3{{1e-3, 2e-3, 2e-3}}, 1.0e-3, 2650.0);
  h.add_sphere(1, Vec3{{4e-3, 2e-3, 2e-3}}, 1.0e-3, 2650.0);
  app::SimulationState state;
  state.box = box;
  state.timestep = 1e-7;
  comm::Decomposition dec(MPI_COMM_WORLD, {{ranks, 1, 1}}, box);
  state.particles.copy_from_host(comm::owned_part(h, box, dec));
  state.comm = MPI_COMM_WORLD;
  app::ContactSettings settings;
  settings.skin = 0.1e-3;
  auto contacts = std::make_shared<app::ContactModule>(settings, paper_material(0.5, 0.5));
  contacts->set_exchange(std::make_shared<comm::GhostExchange>(dec));
  app::Simulation sim(std::move(state), IntegratorSettings{});
  sim.add_module(contacts);
  try {
    sim.setup();
    ADD_FAILURE() << "subdomains 2 mm thick with a 2.1 mm halo were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("thinner than the largest ghost halo"), std::string::npos) << e.what();
  }
}
