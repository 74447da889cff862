// Velocity-Verlet against analytic solutions: free flight, constant force (exact for Verlet),
// constant torque, frozen particles, particles of the deck's [sample] fixed_rotation_types.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "app/config.hpp"
#include "app/input_reader.hpp"
#include "io/lammps_data.hpp"
#include "protocol/sample.hpp"
#include "run/simulation.hpp"

using namespace polydem;
using namespace polydem::app;

namespace {

//! Applies a fixed force and torque to every particle.
class ConstantLoad : public StepModule {
 public:
  ConstantLoad(Vec3 f, Vec3 t) : f_(f), t_(t) {}
  std::string name() const override { return "constant_load"; }
  void compute_forces(SimulationState& s, ForcePass) override {
    auto f = s.particles.force;
    auto t = s.particles.torque;
    const Vec3 fv = f_, tv = t_;
    Kokkos::parallel_for(
        "load", Kokkos::RangePolicy<ExecSpace>(0, s.particles.size()), KOKKOS_LAMBDA(const int i) {
          for (int d = 0; d < 3; ++d) {
            f(i, d) += fv[d];
            t(i, d) += tv[d];
          }
        });
  }

 private:
  Vec3 f_, t_;
};

SimulationState two_particles() {
  HostParticles h;
  h.add_sphere(1, Vec3{{0.0, 0.0, 0.0}}, 0.1, 1000.0);
  h.add_sphere(2, Vec3{{5.0, 5.0, 5.0}}, 0.2, 1000.0);
  h.velocity[0] = Vec3{{1.0, -2.0, 0.5}};
  h.velocity[1] = Vec3{{-0.3, 0.0, 0.7}};
  h.angular_velocity[1] = Vec3{{3.0, 0.0, -1.0}};
  h.flags[1] = 0;
  SimulationState s;
  s.box.lo = Vec3{{-100.0, -100.0, -100.0}};
  s.box.length = Vec3{{200.0, 200.0, 200.0}};
  s.timestep = 1e-3;
  s.particles.copy_from_host(h);
  return s;
}

//! One step of a deforming box with gravity, for the fused-sweep tests: particle 0 frozen (moves
//! by its velocity, not kicked), particle 1 free under a force and a torque.
struct DeformingStep {
  HostParticles particles;
  PeriodicBox before, after;
  double dt = 1e-2;
  VelocityVerlet verlet;
};

DeformingStep deforming_step() {
  const SimulationState s = two_particles();
  DeformingStep step;
  step.particles = s.particles.copy_to_host();
  step.particles.flags[0] = particle_flag::frozen;
  step.particles.force[1] = Vec3{{2.0, -1.0, 0.25}};
  step.particles.torque[1] = Vec3{{0.1, 0.2, -0.3}};
  step.before = s.box;
  step.before.strain_rate = Vec3{{0.3, 0.3, -0.6}};
  step.after = deformed(step.before, step.dt);
  IntegratorSettings settings;
  settings.gravity = Vec3{{0.0, 0.0, -9.81}};
  step.verlet = VelocityVerlet(settings);
  return step;
}

}  // namespace

TEST(Integrator, FreeFlightIsStraightLine) {
  Simulation sim(two_particles(), IntegratorSettings{});
  const HostParticles start = sim.state().particles.copy_to_host();
  sim.setup();
  sim.run(1000);
  const HostParticles end = sim.state().particles.copy_to_host();
  const double t = 1000 * 1e-3;
  for (std::size_t i = 0; i < 2; ++i)
    for (int d = 0; d < 3; ++d) {
      EXPECT_NEAR(end.position[i][d], start.position[i][d] + start.velocity[i][d] * t, 1e-12);
      EXPECT_DOUBLE_EQ(end.velocity[i][d], start.velocity[i][d]);
      EXPECT_DOUBLE_EQ(end.angular_velocity[i][d], start.angular_velocity[i][d]);
    }
}

TEST(Integrator, ConstantForceAndGravityAreExactParabolas) {
  const Vec3 force{{0.5, 0.0, -1.0}}, torque{{0.0, 2e-3, 0.0}};
  IntegratorSettings settings;
  settings.gravity = Vec3{{0.0, 0.0, -9.81}};
  Simulation sim(two_particles(), settings);
  sim.add_module(std::make_unique<ConstantLoad>(force, torque));
  const HostParticles start = sim.state().particles.copy_to_host();
  sim.setup();
  const int steps = 2000;
  sim.run(steps);
  const HostParticles end = sim.state().particles.copy_to_host();
  const double t = steps * 1e-3;
  for (std::size_t i = 0; i < 2; ++i)
    for (int d = 0; d < 3; ++d) {
      const double a = force[d] / start.mass[i] + settings.gravity[d];
      const double scale = 1.0 + std::fabs(0.5 * a * t * t);
      EXPECT_NEAR(end.position[i][d], start.position[i][d] + start.velocity[i][d] * t + 0.5 * a * t * t,
                  1e-12 * scale);
      EXPECT_NEAR(end.velocity[i][d], start.velocity[i][d] + a * t, 1e-12 * scale);
      const double alpha = torque[d] / start.inertia[i];  // I = 2/5 m r^2
      EXPECT_NEAR(end.angular_velocity[i][d], start.angular_velocity[i][d] + alpha * t,
                  1e-12 * (1.0 + std::fabs(alpha * t)));
    }
  EXPECT_DOUBLE_EQ(start.inertia[0], 0.4 * start.mass[0] * 0.01);
}

TEST(Integrator, FrozenParticleKeepsPrescribedVelocity) {
  SimulationState s = two_particles();
  HostParticles h = s.particles.copy_to_host();
  h.flags[0] = particle_flag::frozen;
  s.particles.copy_from_host(h);
  IntegratorSettings settings;
  settings.gravity = Vec3{{0.0, 0.0, -9.81}};
  Simulation sim(std::move(s), settings);
  sim.add_module(std::make_unique<ConstantLoad>(Vec3{{1.0, 1.0, 1.0}}, Vec3{{1.0, 0.0, 0.0}}));
  sim.setup();
  sim.run(500);
  const HostParticles end = sim.state().particles.copy_to_host();
  for (int d = 0; d < 3; ++d) {
    EXPECT_DOUBLE_EQ(end.velocity[0][d], h.velocity[0][d]);
    EXPECT_NEAR(end.position[0][d], h.position[0][d] + 0.5 * h.velocity[0][d], 1e-12);
    EXPECT_DOUBLE_EQ(end.angular_velocity[0][d], 0.0);
  }
  EXPECT_NE(end.velocity[1][2], h.velocity[1][2]);  // the free one did accelerate
}

TEST(Integrator, FusedKickDriftRemapEqualsTheSeparateSweepsBitwise) {
  // The run loop takes the half kick, drift and affine remap of a deforming box in one sweep;
  // it must be the same operations as the kick-drift sweep followed by remap_positions_affine.
  const DeformingStep step = deforming_step();
  HostParticles h = step.particles;
  h.position[1] = Vec3{{37.1, -12.9, 88.3}};
  const PeriodicBox &before = step.before, &after = step.after;
  const double dt = step.dt;
  const VelocityVerlet& verlet = step.verlet;

  Particles fused, separate;
  fused.copy_from_host(h);
  separate.copy_from_host(h);
  verlet.initial_integrate(fused, dt, AffineRemap(before, after));
  verlet.initial_integrate(separate, dt);
  remap_positions_affine(before, after, separate.position, separate.size());
  const HostParticles a = fused.copy_to_host(), b = separate.copy_to_host();
  ASSERT_TRUE(AffineRemap(before, after).changed);
  EXPECT_NE(a.position[1][2], h.position[1][2] + dt * a.velocity[1][2]);  // the remap did move it
  EXPECT_EQ(std::memcmp(a.position.data(), b.position.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.velocity.data(), b.velocity.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.angular_velocity.data(), b.angular_velocity.data(), a.size() * sizeof(Vec3)), 0);
}

TEST(Integrator, FinishingTheLastStepInTheFirstSweepEqualsTheFinalKickThenTheSweepBitwise) {
  // When nothing reads a step's final velocities, the run loop leaves its final half kick to the
  // next step's first sweep. That must be the operations of final_integrate then
  // initial_integrate: free, frozen and fixed-rotation particles, gravity, a deforming box.
  const DeformingStep step = deforming_step();
  HostParticles h = step.particles;
  h.add_sphere(3, Vec3{{-7.0, 3.0, 1.0}}, 0.15, 1000.0);
  h.flags[2] = particle_flag::fixed_rotation;
  h.force[2] = Vec3{{-0.7, 0.3, 1.1}};
  h.torque[2] = Vec3{{0.4, -0.2, 0.1}};
  h.angular_velocity[2] = Vec3{{1.0, 2.0, 3.0}};
  const PeriodicBox &before = step.before, &after = step.after;
  const double dt = step.dt;
  const VelocityVerlet& verlet = step.verlet;

  Particles folded, separate;
  folded.copy_from_host(h);
  separate.copy_from_host(h);
  const double speed_folded = verlet.initial_integrate(folded, dt, AffineRemap(before, after), true);
  verlet.final_integrate(separate, dt);
  const double speed_separate = verlet.initial_integrate(separate, dt, AffineRemap(before, after));
  const HostParticles a = folded.copy_to_host(), b = separate.copy_to_host();
  EXPECT_EQ(speed_folded, speed_separate);
  EXPECT_EQ(std::memcmp(a.position.data(), b.position.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.velocity.data(), b.velocity.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.angular_velocity.data(), b.angular_velocity.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(a.force.data(), b.force.data(), a.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(a.force[1][0], 0.0);  // spent: cleared for the next force pass
  // Both kicks were taken: v = v0 + 2 (dt/2)(F/m + g) for the free one, none for the frozen one.
  EXPECT_DOUBLE_EQ(a.velocity[1][2], h.velocity[1][2] + dt * (h.force[1][2] / h.mass[1] - 9.81));
  EXPECT_EQ(a.velocity[0][2], h.velocity[0][2]);
  EXPECT_EQ(a.angular_velocity[2][0], h.angular_velocity[2][0]);  // fixed rotation
}

// ctest runs two cases at once on the 2-core CI machine, so every case must run on the one
// OpenMP thread tests/CMakeLists.txt asks for: with two each, spinning barriers of four threads
// on two cores once made the long physics cases 10-20x slower. POLYDEM_TEST_THREADS comes first in
// the same ENVIRONMENT list as OMP_NUM_THREADS, so a list cut short still carries it.
TEST(TestHarness, CtestCasesRunOnTheThreadCountTheySet) {
  const char* expected = std::getenv("POLYDEM_TEST_THREADS");
  if (expected == nullptr) GTEST_SKIP() << "not run by ctest";
  EXPECT_EQ(Kokkos::DefaultHostExecutionSpace().concurrency(), std::atoi(expected))
      << "OMP_NUM_THREADS did not reach this test (ENVIRONMENT property lost?)";
}

TEST(Integrator, FixedRotationTypesFromTheDeckKeepTheirSpinUnderTorque) {
  // A data file with a particle of type 1 and one of type 2; the deck holds type 2's rotation.
  const std::string data = ::testing::TempDir() + "polydem_fixed_rotation.data";
  {
    std::ofstream f(data);
    f << "two spheres\n\n2 atoms\n2 atom types\n\n-1 1 xlo xhi\n-1 1 ylo yhi\n-1 1 zlo zhi\n\nAtoms # sphere\n\n"
         "1 1 0.2 1000 -0.5 0 0\n2 2 0.2 1000 0.5 0 0\n";
  }
  auto deck = InputDocument::parse_string(
      "[material]\nshear_modulus = 1e9\ndensity = 1000.0\n[sample]\nfile = \"" + data +
          "\"\nfixed_rotation_types = [2]\n[[stage]]\ntype = \"run\"\nsteps = 1\n",
      "deck.toml");
  const RunConfig config = read_config(deck);
  ASSERT_EQ(config.sample.fixed_rotation_types, std::vector<int>{2});
  LammpsData read = read_lammps_data(data);
  std::remove(data.c_str());
  flag_particles_by_type(read.particles, read.type, config.sample);
  EXPECT_EQ(read.particles.flags[0], 0);
  EXPECT_EQ(read.particles.flags[1], particle_flag::fixed_rotation);

  SimulationState s;
  s.box = read.box;
  s.timestep = 1e-3;
  s.particles.copy_from_host(read.particles);
  Simulation sim(std::move(s), IntegratorSettings{});
  sim.add_module(std::make_unique<ConstantLoad>(Vec3{{1e-3, 0.0, 0.0}}, Vec3{{0.0, 0.0, 1e-4}}));
  sim.setup();
  sim.run(100);
  const HostParticles end = sim.state().particles.copy_to_host();
  EXPECT_GT(end.angular_velocity[0][2], 0.0);  // type 1 spins up under the torque
  EXPECT_GT(end.velocity[0][0], 0.0);
  for (int d = 0; d < 3; ++d) EXPECT_EQ(end.angular_velocity[1][d], 0.0);  // type 2 does not
  EXPECT_NEAR(end.velocity[1][0], end.velocity[0][0], 1e-15);  // but it translates as freely
}
