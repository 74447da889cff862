// Hertz–Mindlin contact physics against analytic solutions and conservation laws.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <tuple>

#include "contact_test_rig.hpp"
#include "physics/material.hpp"

using namespace polydem;
using namespace polydem::app;
using namespace polydem::testing;

namespace {

constexpr double density = 2650.0;
const physics::ElasticMaterial material{29e9, 0.2};

//! Hertz collision time of two spheres at impact speed v (Johnson 1985, eq. 11.24):
//! t_c = 2.868 (m*² / (R* E*² v))^(1/5).
double hertz_collision_time(double r1, double r2, double v) {
  const double m1 = sphere_mass(r1, density), m2 = sphere_mass(r2, density);
  const double m_eff = m1 * m2 / (m1 + m2), r_eff = r1 * r2 / (r1 + r2);
  const double e_star = material.effective_modulus();
  return 2.868 * std::pow(m_eff * m_eff / (r_eff * e_star * e_star * v), 0.2);
}

struct Collision {
  Vec3 v1_before, v2_before, v1_after, v2_after, w1_after, w2_after;
  double energy_before, energy_after;
};

//! Two spheres approaching along x (plus an optional tangential velocity of sphere 1 along y),
//! integrated through the contact until they separate.
Collision collide(double r1, double r2, double speed, const physics::HertzMindlinParams& params,
                  double tangential_speed = 0.0, double dt_given = 0.0) {
  HostParticles h;
  const double gap = 1e-3 * std::min(r1, r2);
  h.add_sphere(1, Vec3{{-r1 - 0.5 * gap, 0.0, 0.0}}, r1, density);
  h.add_sphere(2, Vec3{{r2 + 0.5 * gap, 0.0, 0.0}}, r2, density);
  const double m1 = h.mass[0], m2 = h.mass[1];
  // Centre-of-mass frame: total momentum zero.
  h.velocity[0] = Vec3{{speed * m2 / (m1 + m2), tangential_speed * m2 / (m1 + m2), 0.0}};
  h.velocity[1] = Vec3{{-speed * m1 / (m1 + m2), -tangential_speed * m1 / (m1 + m2), 0.0}};
  const double t_c = hertz_collision_time(r1, r2, speed);
  const double dt = dt_given > 0.0 ? dt_given : t_c / 400.0;
  SimulationState state = open_box_state(h, dt);
  state.box.lo = Vec3{{-4.0 * (r1 + r2), -4.0 * (r1 + r2), -4.0 * (r1 + r2)}};
  state.box.length = Vec3{{8.0 * (r1 + r2), 8.0 * (r1 + r2), 8.0 * (r1 + r2)}};
  Simulation sim(std::move(state), IntegratorSettings{});
  sim.add_module(std::make_shared<FixedListContacts>(params, fixed_list(2, {{0, 1}})));
  sim.setup();
  auto energy = [](const HostParticles& p) {
    double e = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      e += 0.5 * p.mass[i] * norm2(p.velocity[i]) + 0.5 * p.inertia[i] * norm2(p.angular_velocity[i]);
    return e;
  };
  Collision c;
  c.v1_before = h.velocity[0];
  c.v2_before = h.velocity[1];
  c.energy_before = energy(h);
  // Approach (gap / speed), contact (≈ t_c), then a little more to be surely apart.
  const auto steps = static_cast<std::int64_t>((gap / speed + 3.0 * t_c) / dt);
  sim.run(steps);
  const HostParticles end = sim.state().particles.copy_to_host();
  EXPECT_GT(std::sqrt(norm2(end.position[1] - end.position[0])), r1 + r2) << "still in contact";
  c.v1_after = end.velocity[0];
  c.v2_after = end.velocity[1];
  c.w1_after = end.angular_velocity[0];
  c.w2_after = end.angular_velocity[1];
  c.energy_after = energy(end);
  return c;
}

double restitution_of(const Collision& c) {
  return -(c.v2_after[0] - c.v1_after[0]) / (c.v2_before[0] - c.v1_before[0]);
}

}  // namespace

TEST(HertzMindlin, NormalForceFollowsHertzOverFourDecadesOfOverlap) {
  const auto params = paper_material(0.5, 0.3);
  for (double ratio : {1.0, 10.0, 100.0}) {
    const double r1 = 1e-3, r2 = r1 / ratio, r_eff = r1 * r2 / (r1 + r2);
    for (double relative = 1e-6; relative <= 5.01e-2; relative *= std::sqrt(10.0)) {
      const double overlap = relative * r_eff;
      HostParticles h;
      h.add_sphere(1, Vec3{{0.0, 0.0, 0.0}}, r1, density);
      h.add_sphere(2, Vec3{{0.0, 0.0, r1 + r2 - overlap}}, r2, density);
      SimulationState s = open_box_state(h, 1e-9);
      FixedListContacts contacts(params, fixed_list(2, {{1, 0}}));
      s.particles.zero_forces();
      contacts.compute_forces(s, ForcePass::setup);
      const HostParticles out = s.particles.copy_to_host();
      const double analytic = 4.0 / 3.0 * material.effective_modulus() * std::sqrt(r_eff) * std::pow(overlap, 1.5);
      // The overlap itself is a difference of nearby numbers: its rounding sets the tolerance.
      const double tolerance = 1e-12 + 4e-16 * (r1 + r2) / overlap;
      EXPECT_NEAR(out.force[1][2] / analytic, 1.0, tolerance) << "ratio " << ratio << " overlap " << relative;
      EXPECT_NEAR(out.force[0][2] / analytic, -1.0, tolerance);
      EXPECT_EQ(out.force[1][0], 0.0);
      EXPECT_EQ(out.torque[1][1], 0.0);
    }
  }
}

TEST(HertzMindlin, RestitutionIndependentOfSpeedAndSizeRatio) {
  for (double e_in : {0.5, 0.8}) {
    const auto params = paper_material(e_in, 0.0);
    std::vector<double> measured;
    for (double ratio : {1.0, 10.0, 100.0})
      for (double speed : {0.01, 0.1, 1.0}) {
        const double e = restitution_of(collide(1e-3, 1e-3 / ratio, speed, params));
        measured.push_back(e);
        // The damping constant is solved from e exactly (restitution.cpp); 1 % is the collision's
        // time discretisation.
        EXPECT_NEAR(e, e_in, 0.01 * e_in) << "ratio " << ratio << " speed " << speed;
      }
    const auto [lo, hi] = std::minmax_element(measured.begin(), measured.end());
    EXPECT_LT((*hi - *lo) / *lo, 0.01) << "e varies with speed or size ratio, e_in " << e_in;
  }
}

// Why the damping is solved exactly (README, Conventions): LAMMPS's Tsuji polynomial, given e,
// gives a damping constant whose collision rebounds at another e (measured: 0.646 at e = 0.5,
// 0.858 at 0.8). The e that LAMMPS must be given instead (lammps_tsuji_equivalent_restitution,
// what the peer comparisons use) rebounds at e, measured in the same collision.
TEST(HertzMindlin, TsujiPolynomialMissesTheRestitutionItIsGiven) {
  for (double e_in : {0.5, 0.8}) {
    auto params = paper_material(e_in, 0.0);
    params.damping_alpha = physics::tsuji_alpha(e_in);
    const double e_tsuji = restitution_of(collide(1e-3, 1e-3, 0.1, params));
    const double e_lammps = physics::lammps_tsuji_equivalent_restitution(e_in);
    params.damping_alpha = physics::tsuji_alpha(e_lammps);
    const double e_equivalent = restitution_of(collide(1e-3, 1e-3, 0.1, params));
    std::printf("e = %.2f: the Tsuji polynomial's damping rebounds at %.4f (%+.1f %%); given %.4f (%+.1f %%), at %.4f\n",
                e_in, e_tsuji, 100.0 * (e_tsuji - e_in) / e_in, e_lammps, 100.0 * (e_lammps - e_in) / e_in,
                e_equivalent);
    EXPECT_GT(std::fabs(e_tsuji - e_in), 0.05 * e_in) << "the Tsuji polynomial reproduced e";
    EXPECT_NEAR(e_equivalent, e_in, 0.01 * e_in);
  }
}

TEST(HertzMindlin, ElasticFrictionlessCollisionConservesEnergy) {
  const auto params = paper_material(1.0, 0.0);
  EXPECT_EQ(params.damping_alpha, 0.0);
  for (double ratio : {1.0, 10.0}) {
    const Collision c = collide(1e-3, 1e-3 / ratio, 0.5, params);
    EXPECT_NEAR(c.energy_after / c.energy_before, 1.0, 1e-6) << ratio;
    EXPECT_NEAR(restitution_of(c), 1.0, 1e-5);
  }
}

TEST(HertzMindlin, StickBelowCoulombLimitThenSlideAtIt) {
  // Both spheres held (frozen) at a fixed overlap; sphere 1 is dragged tangentially at speed u.
  // Stick: |F_t| = k_t u t exactly (no damping); slide: |F_t| = μ F_n.
  const double mu = 0.3, r = 1e-3, overlap = 1e-6, u = 1e-3, dt = 1e-8;
  const auto params = paper_material(0.5, mu);
  HostParticles h;
  h.add_sphere(1, Vec3{{0.0, 0.0, 0.0}}, r, density);
  h.add_sphere(2, Vec3{{0.0, 0.0, 2 * r - overlap}}, r, density);
  h.flags[0] = h.flags[1] = particle_flag::frozen;
  h.velocity[0] = Vec3{{u, 0.0, 0.0}};
  Simulation sim(open_box_state(h, dt), IntegratorSettings{});
  auto contacts = std::make_shared<FixedListContacts>(params, fixed_list(2, {{0, 1}}));
  sim.add_module(contacts);
  sim.setup();
  const double r_eff = 0.5 * r, a = std::sqrt(r_eff * overlap);
  const double k_t = 8.0 * material.effective_shear_modulus() * a;
  const double f_n = 4.0 / 3.0 * material.effective_modulus() * a * overlap;
  const int stick_steps = static_cast<int>(mu * f_n / (k_t * u * dt)) / 2;
  ASSERT_GT(stick_steps, 50);
  // Force on sphere 1 split along the current normal (the drag tilts it slightly).
  auto split = [](const HostParticles& p, double& normal, double& tangential) {
    Vec3 n = p.position[0] - p.position[1];
    n = (1.0 / std::sqrt(norm2(n))) * n;
    normal = dot(p.force[0], n);
    tangential = std::sqrt(norm2(p.force[0] - normal * n));
  };
  sim.run(stick_steps);
  HostParticles p = sim.state().particles.copy_to_host();
  double fn, ft;
  split(p, fn, ft);
  // Stick: the spring is stretched by the drag, u t, and pulls sphere 1 back: F_t = −k_t u t.
  EXPECT_LT(p.force[0][0], 0.0);
  EXPECT_NEAR(ft / (k_t * u * stick_steps * dt), 1.0, 1e-5);
  EXPECT_LT(ft, mu * fn);
  sim.run(4 * stick_steps);
  p = sim.state().particles.copy_to_host();
  split(p, fn, ft);
  EXPECT_NEAR(ft / (mu * fn), 1.0, 1e-12);  // slide: on the Coulomb limit
  // Torques: the same on both (equal radii), lever arm r − δ/2 times the tangential force.
  EXPECT_NEAR(p.torque[0][1], p.torque[1][1], 1e-12 * std::fabs(p.torque[0][1]));
  const double delta = 2 * r - std::sqrt(norm2(p.position[0] - p.position[1]));
  EXPECT_NEAR(std::sqrt(norm2(p.torque[0])) / ((r - 0.5 * delta) * ft), 1.0, 1e-9);
}

namespace {
//! Integrates the normal and tangential impulse on particle 0 in the current contact frame (the
//! frame turns as the spheres slide past each other, so velocity changes along fixed axes mix).
class ImpulseMeter : public StepModule {
 public:
  std::string name() const override { return "impulse_meter"; }
  void compute_forces(SimulationState& s, ForcePass pass) override {
    if (pass != ForcePass::step) return;
    const HostParticles p = s.particles.copy_to_host();
    Vec3 n = p.position[0] - p.position[1];
    n = (1.0 / std::sqrt(norm2(n))) * n;
    const double fn = dot(p.force[0], n);
    normal += s.timestep * fn;
    tangential += s.timestep * std::sqrt(norm2(p.force[0] - fn * n));
  }
  double normal = 0.0, tangential = 0.0;
};
}  // namespace

TEST(HertzMindlin, SlidingObliqueImpactGivesCoulombImpulseRatio) {
  // Tangential slip far above what the impact can stop (7/2 μ (1+e) v_n for spheres): without
  // damping the contact slides from its first step, so the tangential impulse is exactly μ times
  // the normal one. With damping, the viscous normal force at vanishing overlap makes the first
  // few steps stick while the spring builds up (measured: ratio 0.2995 at e = 0.5).
  const double mu = 0.3, speed = 0.1;
  for (auto [ratio, e, tolerance] : {std::tuple{1.0, 1.0, 1e-9}, std::tuple{10.0, 1.0, 1e-9},
                                     std::tuple{1.0, 0.5, 3e-3}}) {
    const double r1 = 1e-3, r2 = r1 / ratio;
    HostParticles h;
    h.add_sphere(1, Vec3{{-r1 - 1e-9, 0.0, 0.0}}, r1, density);
    h.add_sphere(2, Vec3{{r2 + 1e-9, 0.0, 0.0}}, r2, density);
    h.velocity[0] = Vec3{{speed, 1.0, 0.0}};
    const double dt = hertz_collision_time(r1, r2, speed) / 400.0;
    Simulation sim(open_box_state(h, dt), IntegratorSettings{});
    sim.add_module(std::make_shared<FixedListContacts>(paper_material(e, mu), fixed_list(2, {{0, 1}})));
    auto meter = std::make_shared<ImpulseMeter>();
    sim.add_module(meter);
    sim.setup();
    sim.run(1200);
    const HostParticles end = sim.state().particles.copy_to_host();
    ASSERT_GT(std::sqrt(norm2(end.position[1] - end.position[0])), r1 + r2);  // separated
    ASSERT_GT(meter->normal, 0.0);
    EXPECT_NEAR(meter->tangential / meter->normal, mu, tolerance * mu) << ratio << " e " << e;
    EXPECT_GT(std::fabs(end.angular_velocity[0][2]), 0.0);  // the friction spun it up
  }
}

TEST(HertzMindlin, DensePackingConservesLinearAndAngularMomentum) {
  // A random dense cluster (no periodic contacts) with random velocities and spins, friction,
  // damping: internal forces only, so momentum and angular momentum about the origin are constant.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  HostParticles h;
  std::vector<std::pair<int, int>> pairs;
  const int side = 5;
  const double r = 1e-3;
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j)
      for (int k = 0; k < side; ++k) {
        const double radius = r * (0.985 + 0.005 * (u(rng) + 1.0) / 2.0);
        h.add_sphere(static_cast<GlobalId>(h.size() + 1),
                     Vec3{{1.96 * r * i + 0.003 * r * u(rng), 1.96 * r * j + 0.003 * r * u(rng), 1.96 * r * k}},
                     radius, density);
        h.velocity.back() = Vec3{{0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng)}};
        h.angular_velocity.back() = Vec3{{10 * u(rng), 10 * u(rng), 10 * u(rng)}};
      }
  for (int i = 0; i < static_cast<int>(h.size()); ++i)
    for (int j = i + 1; j < static_cast<int>(h.size()); ++j) pairs.emplace_back(i, j);
  SimulationState s = open_box_state(h, 2e-8);
  Simulation sim(std::move(s), IntegratorSettings{});
  sim.add_module(std::make_shared<FixedListContacts>(paper_material(0.5, 0.3), fixed_list(static_cast<int>(h.size()), pairs)));
  auto totals = [](const HostParticles& p, Vec3& momentum, Vec3& angular, double& scale_p, double& scale_l) {
    momentum = angular = Vec3{{0.0, 0.0, 0.0}};
    scale_p = scale_l = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec3 mv = p.mass[i] * p.velocity[i];
      const Vec3 l = cross(p.position[i], mv) + p.inertia[i] * p.angular_velocity[i];
      momentum = momentum + mv;
      angular = angular + l;
      scale_p += std::sqrt(norm2(mv));
      scale_l += std::sqrt(norm2(l));
    }
  };
  Vec3 p0, l0, p1, l1;
  double sp, sl;
  totals(h, p0, l0, sp, sl);
  sim.setup();
  int touching = 0;
  for (int step = 0; step < 20; ++step) {
    sim.run(20);
    const HostParticles now = sim.state().particles.copy_to_host();
    for (std::size_t i = 0; i < now.size(); ++i) touching += norm2(now.torque[i]) > 0.0;
  }
  EXPECT_GT(touching, 20 * 40);  // the cluster really is in frictional contact throughout
  const HostParticles end = sim.state().particles.copy_to_host();
  totals(end, p1, l1, sp, sl);
  for (int d = 0; d < 3; ++d) {
    EXPECT_NEAR(p1[d], p0[d], 1e-13 * sp) << d;
    EXPECT_NEAR(l1[d], l0[d], 1e-12 * sl) << d;
  }
}

TEST(HertzMindlin, SmallSphereStaysStuckOnLargeFrozenSphereBelowFrictionAngle) {
  // A small sphere rests on top of a large frozen one; gravity is tilted by θ with tan θ = μ/2
  // (inside the friction cone). Rotation is held so the sphere cannot roll: it must stick, the
  // tangential spring holding m g sin θ. Creep (a steady drift of the stuck sphere, reported for
  // velocity Verlet with tangential springs at large size ratio) would show as motion between two
  // late times. Size ratios 1, 10, 100.
  const double mu = 0.3, theta = std::atan(0.5 * mu), g = 9.81, big = 5e-3;
  for (double ratio : {1.0, 10.0, 100.0}) {
    const double small = big / ratio;
    HostParticles h;
    h.add_sphere(1, Vec3{{0.0, 0.0, 0.0}}, big, density);
    h.flags[0] = particle_flag::frozen;
    const double m = sphere_mass(small, density);
    const double r_eff = big * small / (big + small);
    const double normal_modulus = 4.0 / 3.0 * material.effective_modulus();
    const double weight_normal = m * g * std::cos(theta);
    const double overlap = std::pow(weight_normal / (normal_modulus * std::sqrt(r_eff)), 2.0 / 3.0);
    h.add_sphere(2, Vec3{{0.0, 0.0, big + small - overlap}}, small, density);
    h.flags[1] = particle_flag::fixed_rotation;
    // The only contact sets the time step: 1/50 of its normal oscillation period.
    const double k_n = 2.0 * material.effective_modulus() * std::sqrt(r_eff * overlap);
    const double period = 2.0 * M_PI * std::sqrt(m / k_n);
    const double dt = period / 50.0;
    IntegratorSettings settings;
    settings.gravity = Vec3{{g * std::sin(theta), 0.0, -g * std::cos(theta)}};
    SimulationState s = open_box_state(h, dt);
    s.box.lo = Vec3{{-4 * big, -4 * big, -4 * big}};
    s.box.length = Vec3{{8 * big, 8 * big, 8 * big}};
    Simulation sim(std::move(s), settings);
    sim.add_module(std::make_shared<FixedListContacts>(paper_material(0.5, mu, 1.0), fixed_list(2, {{1, 0}})));
    sim.setup();
    sim.run(50 * 50);  // 50 periods: the elastic transient has died out
    const double x1 = sim.state().particles.copy_to_host().position[1][0];
    sim.run(200 * 50);  // 200 more
    const HostParticles end = sim.state().particles.copy_to_host();
    const double x2 = end.position[1][0];
    const double k_t = 8.0 * material.effective_shear_modulus() * std::sqrt(r_eff * overlap);
    const double elastic_shift = m * g * std::sin(theta) / k_t;  // the stuck spring's stretch
    EXPECT_LT(std::fabs(x2 - x1), 1e-3 * elastic_shift) << "creep at size ratio " << ratio;
    RecordProperty("drift_over_elastic_shift_ratio_" + std::to_string(static_cast<int>(ratio)),
                   std::to_string(std::fabs(x2 - x1) / elastic_shift));
    EXPECT_LT(std::fabs(x2), 2.0 * elastic_shift) << "slid at size ratio " << ratio;
    EXPECT_NEAR(end.velocity[1][0], 0.0, 1e-6 * g * dt * 1e3);
  }
}

TEST(HertzMindlin, RestitutionAtTheAutomaticTimeStepConvergesWithTimeStep) {
  // e = 0.3, equal spheres at 1 m/s, from the automatic Δt (t_c/Δt ≈ 60) down to Δt/8. The normal
  // damping sees the half-step velocity at the full-step overlap (the same in both tangential
  // updates: the impact is head-on), which leaves an error of first order in Δt (measured:
  // −4.0e-3, −1.0e-3, −7.9e-4, −4.9e-4 at Δt, Δt/2, Δt/4, Δt/8); it must shrink with Δt.
  const auto params = paper_material(0.3, 0.0);
  const double r = 1e-3, m = sphere_mass(r, density);
  const double dt = physics::automatic_timestep(material, m, r);
  std::vector<double> error;
  for (double f : {1.0, 0.5, 0.25, 0.125}) error.push_back(restitution_of(collide(r, r, 1.0, params, 0.0, dt * f)) - 0.3);
  EXPECT_LT(std::fabs(error[0]), 0.02 * 0.3) << "at the automatic time step";
  for (std::size_t k = 1; k < error.size(); ++k) EXPECT_LT(std::fabs(error[k]), std::fabs(error[k - 1])) << k;
  EXPECT_LT(std::fabs(error[3]), 0.25 * std::fabs(error[0]));
  RecordProperty("restitution_error_dt_auto", std::to_string(error[0]));
  RecordProperty("restitution_error_dt_auto_over_8", std::to_string(error[3]));
}
