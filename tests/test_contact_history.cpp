// Contact history across neighbor-list rebuilds and particle reordering, and determinism of
// whole runs. A rebuild that dropped, scrambled or mis-signed a tangential spring fails here.
#include <gtest/gtest.h>

#include <cstring>

#include <algorithm>
#include <map>
#include <numeric>
#include <random>

#include "run/contact_module.hpp"
#include "contact_test_rig.hpp"
#include "neighbor/neighbor_search.hpp"
#include "packing_fixture.hpp"

using namespace polydem;
using namespace polydem::testing;

namespace {

//! A distinct value per unordered pair, antisymmetric in (i, j) as the tangential displacement
//! of i relative to j is.
Vec3 pair_value(GlobalId a, GlobalId b) {
  const GlobalId lo = std::min(a, b), hi = std::max(a, b);
  std::mt19937_64 rng(static_cast<std::uint64_t>(lo) * 1000003ULL + static_cast<std::uint64_t>(hi));
  std::uniform_real_distribution<double> u(-1e-6, 1e-6);
  const Vec3 v{{u(rng), u(rng), u(rng)}};
  return a < b ? v : -1.0 * v;
}

struct ListOnHost {
  std::vector<int> offsets, neighbors;
};
ListOnHost to_host(const neighbor::NeighborList& list) {
  ListOnHost h;
  auto o = Kokkos::create_mirror_view_and_copy(HostSpace(), list.offsets);
  auto n = Kokkos::create_mirror_view_and_copy(HostSpace(), list.neighbors);
  h.offsets.assign(o.data(), o.data() + o.extent(0));
  h.neighbors.assign(n.data(), n.data() + n.extent(0));
  return h;
}

}  // namespace

TEST(ContactHistory, FollowsEveryPairThroughReorderAndRebuildWithAnotherSearch) {
  app::GeneratedSample g = dense_packing("log-linear", 5.0, 800, 0.5, 21);
  Particles particles;
  particles.copy_from_host(g.particles);
  const double skin = 0.1e-3 / 5.0;

  // First list: brute force, input order. Give every slot its pair's value.
  auto brute = neighbor::make_neighbor_search("brute", 0);
  neighbor::NeighborList first;
  brute->build(particles, g.box, skin, first);
  physics::ContactForces forces(paper_material(0.5, 0.3));
  forces.adopt_list(first, Kokkos::View<int*, MemSpace>());
  const ListOnHost l1 = to_host(first);
  auto history = Kokkos::create_mirror_view(forces.tangential_history());
  const std::vector<GlobalId>& id1 = g.particles.id;
  for (int i = 0; i + 1 < static_cast<int>(l1.offsets.size()); ++i)
    for (int s = l1.offsets[i]; s < l1.offsets[i + 1]; ++s) {
      const Vec3 v = pair_value(id1[i], id1[l1.neighbors[s]]);
      for (int d = 0; d < 3; ++d) history(s, d) = v[d];
    }
  Kokkos::deep_copy(forces.tangential_history(), history);
  ASSERT_GT(first.pairs(), 1000);

  // Shuffle the particles, then rebuild with the multi-level search and a larger skin, so that
  // the pair orientation changes for many pairs and new pairs appear.
  std::vector<int> perm(particles.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(5));
  Kokkos::View<int*, MemSpace> order("order", perm.size());
  auto order_host = Kokkos::create_mirror_view(order);
  for (std::size_t k = 0; k < perm.size(); ++k) order_host(k) = perm[k];
  Kokkos::deep_copy(order, order_host);
  permute(particles, order);
  auto multi = neighbor::make_neighbor_search("multi", 2);
  neighbor::NeighborList second;
  multi->build(particles, g.box, 2.0 * skin, second);
  forces.adopt_list(second, order);

  const ListOnHost l2 = to_host(second);
  const HostParticles p2 = particles.copy_to_host();
  std::map<std::pair<GlobalId, GlobalId>, bool> in_first;
  for (int i = 0; i + 1 < static_cast<int>(l1.offsets.size()); ++i)
    for (int s = l1.offsets[i]; s < l1.offsets[i + 1]; ++s) {
      const GlobalId a = id1[i], b = id1[l1.neighbors[s]];
      in_first[{std::min(a, b), std::max(a, b)}] = true;
    }
  const auto h2 = Kokkos::create_mirror_view_and_copy(HostSpace(), forces.tangential_history());
  int carried = 0, fresh = 0, flipped = 0;
  for (int i = 0; i + 1 < static_cast<int>(l2.offsets.size()); ++i)
    for (int s = l2.offsets[i]; s < l2.offsets[i + 1]; ++s) {
      const GlobalId a = p2.id[i], b = p2.id[l2.neighbors[s]];
      const bool old = in_first.count({std::min(a, b), std::max(a, b)}) > 0;
      const Vec3 expected = old ? pair_value(a, b) : Vec3{{0.0, 0.0, 0.0}};
      for (int d = 0; d < 3; ++d) ASSERT_EQ(h2(s, d), expected[d]) << "pair " << a << "-" << b;
      carried += old;
      fresh += !old;
      flipped += old && a > b;
    }
  EXPECT_EQ(carried, first.pairs());  // every old pair is still there, with its own spring
  EXPECT_GT(fresh, 0);
  EXPECT_GT(flipped, 100);            // and the orientation flip was exercised
}

namespace {
//! A granular gas (non-touching cloud at solid fraction 0.3, fast random velocities and spins)
//! under a box shear, run through the real contact module: search, rebuilds, locality sort,
//! history transfer. Frictional collisions make and break contacts throughout. Returns the final
//! state in id order.
HostParticles run_gas(const std::string& method, int levels, int steps,
                      physics::Assembly assembly = physics::Assembly::automatic) {
  app::Simulation sim(gas_state(), IntegratorSettings{});
  app::ContactSettings settings;
  settings.method = method;
  settings.levels = levels;
  settings.skin = 0.02e-3;
  settings.max_overlap_ratio = 1.0;
  auto contacts = std::make_shared<app::ContactModule>(settings, paper_material(0.5, 0.3));
  contacts->forces().set_assembly(assembly);
  sim.add_module(contacts);
  sim.setup();
  sim.run(steps);
  EXPECT_GT(contacts->rebuilds(), 3) << "the run must exercise rebuilds";
  int touching = 0;
  const auto counts = Kokkos::create_mirror_view_and_copy(
      HostSpace(), contacts->forces().contact_counts(sim.state().particles, sim.state().box));
  for (std::size_t i = 0; i < counts.extent(0); ++i) touching += counts(i) > 0;
  EXPECT_GT(touching, 20) << "the run must have contacts at the end";
  HostParticles p = sim.state().particles.copy_to_host();
  std::vector<std::size_t> by_id(p.size());
  std::iota(by_id.begin(), by_id.end(), 0);
  std::sort(by_id.begin(), by_id.end(), [&](std::size_t a, std::size_t b) { return p.id[a] < p.id[b]; });
  HostParticles sorted;
  sorted.resize(p.size());
  for (std::size_t k = 0; k < by_id.size(); ++k) {
    sorted.id[k] = p.id[by_id[k]];
    sorted.position[k] = p.position[by_id[k]];
    sorted.velocity[k] = p.velocity[by_id[k]];
    sorted.angular_velocity[k] = p.angular_velocity[by_id[k]];
  }
  return sorted;
}
}  // namespace

TEST(ContactHistory, SameInputSameThreadsSameTrajectoryBitwise) {
  const HostParticles a = run_gas("multi", 2, 1500);
  const HostParticles b = run_gas("multi", 2, 1500);
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int d = 0; d < 3; ++d) {
      ASSERT_EQ(a.position[i][d], b.position[i][d]) << i;
      ASSERT_EQ(a.angular_velocity[i][d], b.angular_velocity[i][d]) << i;
    }
}

TEST(ContactHistory, SerialAndGatherAssemblyGiveTheSameBits) {
  // The serial pass adds each pair's share to j in the gather's order: the same trajectory,
  // bit for bit (memcmp: signed zeros included), through contacts made and lost and rebuilds.
  // The host lane passes (serial, lanes) compute the law as a vector loop over structure-of-
  // arrays lanes; the gather runs the device pass (one row per thread, branching per pair).
  const HostParticles a = run_gas("multi", 2, 1500, physics::Assembly::gather);
  for (const auto assembly : {physics::Assembly::serial, physics::Assembly::lanes, physics::Assembly::blocks}) {
    const HostParticles b = run_gas("multi", 2, 1500, assembly);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(std::memcmp(a.position.data(), b.position.data(), a.size() * sizeof(Vec3)), 0);
    EXPECT_EQ(std::memcmp(a.velocity.data(), b.velocity.data(), a.size() * sizeof(Vec3)), 0);
    EXPECT_EQ(std::memcmp(a.angular_velocity.data(), b.angular_velocity.data(), a.size() * sizeof(Vec3)), 0);
  }
  // the serial path is the one taken when asked for (host memory)
  physics::ContactForces probe(paper_material(0.5, 0.3));
  probe.set_assembly(physics::Assembly::serial);
  EXPECT_EQ(probe.assembly_in_use(), physics::Assembly::serial);
}

TEST(ContactHistory, MultiAndBrutePathsAgreeThroughRebuilds) {
  // Different searches give different list orders and orientations; with history carried
  // correctly only summation order differs. A dropped history would change velocities at O(1).
  const HostParticles a = run_gas("multi", 2, 1500);
  const HostParticles b = run_gas("brute", 0, 1500);
  double worst = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    scale = std::max(scale, std::sqrt(norm2(a.angular_velocity[i])));
    worst = std::max(worst, std::sqrt(norm2(a.angular_velocity[i] - b.angular_velocity[i])));
  }
  EXPECT_LT(worst, 1e-9 * scale);
}

TEST(ContactSafety, NonFiniteStateStopsTheRunNamingTheParticle) {
  app::GeneratedSample g = dense_packing("linear", 2.0, 200, 0.3, 4);
  g.particles.velocity[17][1] = std::nan("");
  app::SimulationState s;
  s.box = g.box;
  s.timestep = 1e-9;
  s.step = 42;
  s.particles.copy_from_host(g.particles);
  app::ContactSettings settings;
  settings.method = "bin";
  settings.skin = 1e-5;
  settings.max_overlap_ratio = 1.0;
  app::ContactModule contacts(settings, paper_material(0.5, 0.3));
  contacts.setup(s);
  try {
    contacts.check_safety(s);
    FAIL() << "no stop";
  } catch (const app::SafetyStop& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("step 42"), std::string::npos) << what;
    EXPECT_NE(what.find("particle id " + std::to_string(g.particles.id[17])), std::string::npos) << what;
  }
}

namespace {
//! Reads the end of a step as a servo or an output does, and says which steps it reads:
//! `read_every_step`, or only step `read_step`. At `read_step` it keeps the velocities and the
//! stress sums; at `probe_step` whether the contact pass kept its per-contact forces, and the
//! velocities as they are then.
class EndOfStepReader : public app::StepModule {
 public:
  EndOfStepReader(std::shared_ptr<const app::ContactModule> contacts, bool read_every_step, std::int64_t read_step,
                  std::int64_t probe_step)
      : contacts_(std::move(contacts)), every_(read_every_step), read_step_(read_step), probe_step_(probe_step) {}
  std::string name() const override { return "end_of_step_reader"; }
  app::StepReads reads_of_step(const app::SimulationState& state) const override {
    if (every_ || state.step + 1 == read_step_) return app::StepReads{};
    return app::StepReads{false, false};
  }
  void end_of_step(app::SimulationState& state) override {
    if (state.step == read_step_) {
      velocities_at_read = state.particles.copy_to_host().velocity;
      stress_at_read = contacts_->contact_sums(state).force_branch[0][0];
    }
    if (state.step == probe_step_) {
      kept_at_probe = contacts_->forces().slot_forces_kept();
      velocities_at_probe = state.particles.copy_to_host().velocity;
      try {
        contacts_->contact_sums(state);
      } catch (const std::logic_error&) {
        sums_refused_at_probe = true;
      }
    }
  }
  std::vector<Vec3> velocities_at_read, velocities_at_probe;
  double stress_at_read = 0.0;
  bool kept_at_probe = true, sums_refused_at_probe = false;

 private:
  std::shared_ptr<const app::ContactModule> contacts_;
  bool every_;
  std::int64_t read_step_, probe_step_;
};

struct ReadRun {
  HostParticles end;
  std::shared_ptr<EndOfStepReader> reader;
};

ReadRun run_gas_read(bool read_every_step, std::int64_t read_step, std::int64_t probe_step, int steps) {
  app::Simulation sim(gas_state(), IntegratorSettings{});
  app::ContactSettings settings;
  settings.method = "multi";
  settings.levels = 2;
  settings.skin = 0.02e-3;
  settings.max_overlap_ratio = 1.0;
  settings.check_interval = 1000000;  // no safety check inside the run: only the reader reads
  auto contacts = std::make_shared<app::ContactModule>(settings, paper_material(0.5, 0.3));
  contacts->forces().set_assembly(physics::Assembly::serial);  // the path that can skip the slot forces
  sim.add_module(contacts);
  ReadRun r;
  r.reader = std::make_shared<EndOfStepReader>(contacts, read_every_step, read_step, probe_step);
  sim.add_module(r.reader);
  sim.setup();
  EXPECT_EQ(sim.run(steps), steps);
  EXPECT_GT(contacts->rebuilds(), 1) << "the run must exercise rebuilds";
  r.end = sim.state().particles.copy_to_host();
  return r;
}
}  // namespace

TEST(StepReads, WorkNobodyReadsIsLeftOutWithoutChangingABit) {
  // The loop skips the per-contact force stores of a step that no module reads and folds its
  // final half kick into the next step's first sweep. A reader of every step and a reader of
  // one step must see the same bits at that step and end in the same state; in between, the
  // second run's contact pass really did leave the forces out (and contact_sums refuses them)
  // and its velocities really are those before the final kick.
  constexpr std::int64_t kRead = 37, kProbe = 52;
  constexpr int kSteps = 80;
  const ReadRun every = run_gas_read(true, kRead, kProbe, kSteps);
  const ReadRun once = run_gas_read(false, kRead, kProbe, kSteps);
  const std::size_t n = every.end.size();
  ASSERT_EQ(once.end.size(), n);
  EXPECT_EQ(std::memcmp(every.end.position.data(), once.end.position.data(), n * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(every.end.velocity.data(), once.end.velocity.data(), n * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(every.end.angular_velocity.data(), once.end.angular_velocity.data(), n * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(every.end.force.data(), once.end.force.data(), n * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(every.end.torque.data(), once.end.torque.data(), n * sizeof(Vec3)), 0);
  ASSERT_EQ(every.reader->velocities_at_read.size(), n);
  ASSERT_EQ(once.reader->velocities_at_read.size(), n);
  EXPECT_EQ(std::memcmp(every.reader->velocities_at_read.data(), once.reader->velocities_at_read.data(),
                        n * sizeof(Vec3)),
            0);
  EXPECT_NE(every.reader->stress_at_read, 0.0);
  EXPECT_EQ(every.reader->stress_at_read, once.reader->stress_at_read);
  // At the step nobody declared: forces kept and velocities complete in the first run only.
  EXPECT_TRUE(every.reader->kept_at_probe);
  EXPECT_FALSE(every.reader->sums_refused_at_probe);
  EXPECT_FALSE(once.reader->kept_at_probe);
  EXPECT_TRUE(once.reader->sums_refused_at_probe);
  ASSERT_EQ(once.reader->velocities_at_probe.size(), n);
  EXPECT_NE(std::memcmp(every.reader->velocities_at_probe.data(), once.reader->velocities_at_probe.data(),
                        n * sizeof(Vec3)),
            0);
}

namespace {

//! A dense packing (log-linear PSD, χ = 5, 3000 spheres at φ = 0.64, ~6 contacts per sphere)
//! with random velocities and spins, so that the springs load within a few passes.
app::GeneratedSample moving_dense_packing(unsigned packing_seed, unsigned velocity_seed) {
  app::GeneratedSample g = dense_packing("log-linear", 5.0, 3000, 0.64, packing_seed);
  std::mt19937_64 rng(velocity_seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (std::size_t i = 0; i < g.particles.size(); ++i) {
    g.particles.velocity[i] = Vec3{{0.1 * n01(rng), 0.1 * n01(rng), 0.1 * n01(rng)}};
    g.particles.angular_velocity[i] = Vec3{{50.0 * n01(rng), 50.0 * n01(rng), 50.0 * n01(rng)}};
  }
  return g;
}

//! The sample on the device, its list (skin 0.02 mm) built and adopted by `forces`.
Particles with_adopted_list(const app::GeneratedSample& g, neighbor::NeighborSearch& search,
                            physics::ContactForces& forces) {
  Particles p;
  p.copy_from_host(g.particles);
  neighbor::NeighborList list;
  search.build(p, g.box, 0.02e-3, list);
  forces.adopt_list(list, Kokkos::View<int*, MemSpace>());
  return p;
}

}  // namespace

TEST(ContactForces, BlocksAssemblyGivesTheSerialBitsForAnyBlockCount) {
  // The blocks assembly (host threads) sums a partner's share at once only in the block that
  // holds the partner's first slot and lists the rest for after: every partner sum then gets its
  // shares in slot order from zero, as in the serial pass. Here a dense packing (~6 contacts per
  // sphere, so most partners get three or more shares and the order of additions shows in the
  // bits), three passes so that the springs are loaded, blocks taken last first.
  const app::GeneratedSample g = moving_dense_packing(17, 4);
  auto search = neighbor::make_neighbor_search("multi", 2);
  const auto pass = [&](physics::Assembly assembly, int blocks, long long* listed) {
    physics::ContactForces forces(paper_material(0.5, 0.3));
    forces.set_assembly(assembly);
    forces.set_block_count(blocks);
    Particles p = with_adopted_list(g, *search, forces);
    for (int k = 0; k < 3; ++k) {
      p.zero_forces();
      forces.compute(p, g.box, 2e-8, true, k == 2);
    }
    if (listed) *listed = forces.listed_shares();
    EXPECT_EQ(forces.slot_forces_kept(), true);
    return p.copy_to_host();
  };
  const HostParticles serial = pass(physics::Assembly::serial, 0, nullptr);
  int touching = 0;
  for (std::size_t i = 0; i < serial.size(); ++i) touching += norm2(serial.torque[i]) > 0.0;
  ASSERT_GT(touching, 2500);
  for (const int blocks : {1, 2, 3, 7, 16}) {
    long long listed = -1;
    const HostParticles b = pass(physics::Assembly::blocks, blocks, &listed);
    const std::size_t n = serial.size();
    EXPECT_EQ(std::memcmp(serial.force.data(), b.force.data(), n * sizeof(Vec3)), 0) << blocks << " blocks";
    EXPECT_EQ(std::memcmp(serial.torque.data(), b.torque.data(), n * sizeof(Vec3)), 0) << blocks << " blocks";
    if (blocks == 1) EXPECT_EQ(listed, 0);
    else EXPECT_GT(listed, 0) << blocks << " blocks: no share was listed, the merge went untested";
  }
}

TEST(ContactForces, BlocksAssemblyGivesTheSerialBitsForAnyBlockShares) {
  // The default blocks path: a static split whose boundaries the balance moves by measured time.
  // Its bits must not depend on where the boundaries lie: uneven shares set by hand (2 and 3
  // blocks), and the balance's own shares after 60 passes (it may have moved them, from timings
  // nobody controls here), each against the serial pass. Run again on two threads by ctest.
  const app::GeneratedSample g = moving_dense_packing(23, 9);
  auto search = neighbor::make_neighbor_search("multi", 2);
  const auto pass = [&](physics::Assembly assembly, const std::vector<double>& shares, int passes,
                        std::vector<double>* shares_after, const std::vector<double>& midway = {}) {
    physics::ContactForces forces(paper_material(0.5, 0.3));
    forces.set_assembly(assembly);
    if (!shares.empty()) forces.set_block_shares(shares);
    Particles p = with_adopted_list(g, *search, forces);
    for (int k = 0; k < passes; ++k) {
      if (k == passes / 2 && !midway.empty()) forces.set_block_shares(midway);  // boundaries moved on one list
      p.zero_forces();
      forces.compute(p, g.box, 2e-9, true, k == passes - 1);
    }
    if (shares_after) *shares_after = forces.block_shares();
    return p.copy_to_host();
  };
  const std::size_t n = g.particles.size();
  for (const auto& shares : std::vector<std::vector<double>>{{0.2, 0.8}, {0.7, 0.1, 0.2}, {}}) {
    const int passes = shares.empty() ? 60 : 3;
    const HostParticles serial = pass(physics::Assembly::serial, {}, passes, nullptr);
    std::vector<double> after;
    const HostParticles b = pass(physics::Assembly::blocks, shares, passes, &after);
    const std::string what = shares.empty() ? "the balance's shares" : std::to_string(shares.size()) + " set shares";
    EXPECT_EQ(std::memcmp(serial.force.data(), b.force.data(), n * sizeof(Vec3)), 0) << what;
    EXPECT_EQ(std::memcmp(serial.torque.data(), b.torque.data(), n * sizeof(Vec3)), 0) << what;
    double sum = 0.0;
    for (const double s : after) {
      EXPECT_GT(s, 0.0) << what;
      sum += s;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12) << what;
    if (!shares.empty()) {
      ASSERT_EQ(after.size(), shares.size());  // the balance's window (20 passes) not reached: as set
      for (std::size_t k = 0; k < shares.size(); ++k) EXPECT_NEAR(after[k], shares[k], 1e-15);
    } else {
      EXPECT_EQ(static_cast<int>(after.size()), Kokkos::DefaultHostExecutionSpace().concurrency());
    }
  }
  // Boundaries moved between passes over one list (as the balance moves them): the per-slot
  // choice of which shares go to the partner at once must follow.
  const HostParticles serial = pass(physics::Assembly::serial, {}, 6, nullptr);
  const HostParticles moved = pass(physics::Assembly::blocks, {0.8, 0.2}, 6, nullptr, {0.3, 0.7});
  EXPECT_EQ(std::memcmp(serial.force.data(), moved.force.data(), n * sizeof(Vec3)), 0) << "boundaries moved";
  EXPECT_EQ(std::memcmp(serial.torque.data(), moved.torque.data(), n * sizeof(Vec3)), 0) << "boundaries moved";
}

TEST(BlockBalance, SharesFollowTheMeasuredSpeeds) {
  // Block 0 did 600 slots in 3 s (200 per s), block 1 600 in 1 s (600 per s): balanced shares
  // are 200 / 800 and 600 / 800, where every block takes 1 / 800 s per slot of the list.
  physics::BlockTimes times;
  times.slots = {600.0, 600.0};
  times.seconds = {3.0, 1.0};
  bool changed = false;
  std::vector<double> next = physics::balanced_block_shares({0.5, 0.5}, times, 0.03, changed);
  ASSERT_TRUE(changed);
  EXPECT_NEAR(next[0], 0.25, 1e-15);
  EXPECT_NEAR(next[1], 0.75, 1e-15);
  // Already balanced within the tolerance: 0.26 / 200 against 1 / 800 is 4 % over, 0.255 2 %.
  next = physics::balanced_block_shares({0.26, 0.74}, times, 0.03, changed);
  EXPECT_TRUE(changed);
  next = physics::balanced_block_shares({0.255, 0.745}, times, 0.03, changed);
  EXPECT_FALSE(changed);
  EXPECT_EQ(next, (std::vector<double>{0.255, 0.745}));
  // A block with no time or no slots in the window tells nothing: shares kept.
  times.seconds = {0.0, 1.0};
  next = physics::balanced_block_shares({0.5, 0.5}, times, 0.03, changed);
  EXPECT_FALSE(changed);
  // A block 1000 times slower keeps a floor of 0.1 / blocks, so that its speed is still measured.
  times.slots = {1.0, 1000.0};
  times.seconds = {1.0, 1.0};
  next = physics::balanced_block_shares({0.5, 0.5}, times, 0.03, changed);
  ASSERT_TRUE(changed);
  EXPECT_NEAR(next[0], 0.05 / (0.05 + 1000.0 / 1001.0), 1e-15);
  EXPECT_NEAR(next[0] + next[1], 1.0, 1e-15);
}
