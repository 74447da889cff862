// Rolling contacts against rigid-body mechanics: the groove roll-off test of Vyas et al.
// (Comput. Phys. Commun. 310, 109524, 2025), the single-sphere roll-off, and a sphere clamped
// between two frozen spheres. These are the cases in which a tangential spring updated with
// velocities and normals of different time levels sticks where the grain should roll
// (physics/hertz_mindlin.hpp, TangentialUpdate).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "contact_test_rig.hpp"
#include "physics/material.hpp"

using namespace polydem;
using namespace polydem::app;
using namespace polydem::testing;

namespace {
constexpr double density = 2650.0;
const physics::ElasticMaterial material{29e9, 0.2};
constexpr double kDegree = M_PI / 180.0;
//! High enough that the sphere rolls without slipping until it separates: at μ = 10 a fine sphere
//! in the groove slips before (at ratio 50 the springs' torque-free parts, stretched as it sank
//! in, take much of μN), and separates 3-4 degrees late, which is not the rigid rolling answer.
constexpr double kFriction = 1000.0;
//! The free sphere's static overlap under its weight, as a fraction of its radius (gravity is
//! scaled to give it; the rigid answer is independent of g). What remains of the deviation from
//! rigid rolling at converged Δt is the contacts' compliance: at ratio 1 it was 1.2 degrees at
//! 1e-3 and 0.43 at 1e-4 (single sphere), at ratio 50 in the groove −1.4 and −0.6 (θ0 = 25°).
constexpr double kStaticOverlap = 1e-4;

//! Rigid rolling of a sphere (radius r) in the groove on top of two touching frozen spheres
//! (radius R, centres (±R, 0, 0)), released from rest at angle θ0 from the vertical in the
//! plane x = 0. Its centre stays at distance R + r from both centres: on the circle of radius
//! ρ = sqrt((R + r)² − R²) about the x axis, at angle θ. Each contact normal makes the angle β with
//! the radial direction e_ρ, cos β = ρ/(R + r) (β = 0: the single sphere, one contact).
//! Rolling without slip on both contacts: the contact points have zero velocity, so ω is along the
//! axis and the centre speed is V = ρθ' = ω r cos β (r cos β: the centre's distance from the line
//! through the two contact points). Kinetic energy ½ m V² + ½ (2/5) m r² ω² = ½ m k V², with
//! k = 1 + 2/(5 cos²β); energy: ½ m k ρ² θ'² = m g ρ (cos θ0 − cos θ).
//! Radial balance (the tangential forces along the rolling direction have no radial part, and the
//! torque-free tangential parts are zero for a rigid grain): m(−ρθ'²) = 2 N cos β − m g cos θ, so
//! 2 N cos β = m g [cos θ − 2 (cos θ0 − cos θ)/k], which is zero at cos θ_s = 2 cos θ0/(k + 2).
//! The single sphere on one sphere (k = 7/5, N in place of 2 N cos β): cos θ_s = (10/17) cos θ0.
double rigid_separation_angle(double cos_beta, double theta0) {
  const double k = 1.0 + 2.0 / (5.0 * cos_beta * cos_beta);
  return std::acos(2.0 * std::cos(theta0) / (k + 2.0));
}

//! Stops the run when every contact of the free sphere (particle `free`) has opened, recording
//! its angle then about the x axis, measured from +z towards +y.
class SeparationWatch : public StepModule {
 public:
  SeparationWatch(int free, std::vector<int> supports) : free_(free), supports_(std::move(supports)) {}
  std::string name() const override { return "separation_watch"; }
  void end_of_step(SimulationState& s) override {
    auto x = Kokkos::create_mirror_view_and_copy(HostSpace(), s.particles.position);
    auto r = Kokkos::create_mirror_view_and_copy(HostSpace(), s.particles.radius);
    const Vec3 xf{{x(free_, 0), x(free_, 1), x(free_, 2)}};
    bool touching = false;
    for (int j : supports_) {
      const Vec3 branch = xf - Vec3{{x(j, 0), x(j, 1), x(j, 2)}};
      touching = touching || norm2(branch) < (r(free_) + r(j)) * (r(free_) + r(j));
    }
    angle = std::atan2(xf[1], xf[2]);
    if (!touching && !separated) {
      separated = true;
      separation_angle = angle;
    }
  }
  bool stop_requested(const SimulationState&) const override {
    return separated || angle > 0.75 * M_PI;  // or it has rolled round under the supports
  }
  bool separated = false;
  double separation_angle = std::numeric_limits<double>::quiet_NaN();
  double angle = 0.0;

 private:
  int free_;
  std::vector<int> supports_;
};

struct RollOff {
  double angle = std::numeric_limits<double>::quiet_NaN();  //!< at separation (NaN: never)
  double expected = 0.0;                                     //!< rigid rolling
  std::int64_t steps = 0;
};

//! The free sphere (radius R/ratio) released at rest at θ0 on `supports` (1: one frozen sphere of
//! radius R at the origin; 2: the groove on two touching ones), with the time step `dt_factor` times
//! the automatic one, μ = kFriction, e = 0.5, no tangential damping.
RollOff roll_off(int supports, double ratio, double theta0, double dt_factor, physics::TangentialUpdate update) {
  const double big = 1e-3, small = big / ratio;
  const double e_star = material.effective_modulus();
  const double r_eff = big * small / (big + small);
  // δ/r = (3 m g / (4 E* sqrt(R*) r^{3/2}))^{2/3} = kStaticOverlap for one contact carrying m g.
  const double m = sphere_mass(small, density);
  const double target = kStaticOverlap * small;
  const double g = 4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(target, 1.5) / m;
  const double centres = big + small;
  const double rho = supports == 1 ? centres : std::sqrt(centres * centres - big * big);
  const double cos_beta = rho / centres;
  // The start: at rest at θ0, settled into the support(s) as a grain slowly set down there would
  // be: sunk by Δρ from touching, the overlap δ = Δρ cos β on each contact and the tangential
  // spring stretched by that sinking's tangential part, Δρ sin β (zero for one support). A
  // sphere dropped from touching instead bounces, and its springs are released on the rebound
  // (the normal force clamped at zero), which leaves them stretched the wrong way. Radial balance
  // at θ0 (the rolling direction is left unbalanced, so it starts to roll):
  //   Σ [N(δ) cos β + k_t(δ) Δρ sin²β] = m g cos θ0, N = (4/3) E* sqrt(R*) δ^{3/2}, k_t = 8 G* sqrt(R* δ).
  const double g_star = material.effective_shear_modulus();
  const auto radial_support = [&](double sink) {
    const double delta = sink * cos_beta;
    const double sin2 = 1.0 - cos_beta * cos_beta;
    return supports * (4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(delta, 1.5) * cos_beta +
                       8.0 * g_star * std::sqrt(r_eff * delta) * sink * sin2);
  };
  double lo = 0.0, hi = small;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (radial_support(mid) < m * g * std::cos(theta0) ? lo : hi) = mid;
  }
  const double sink = 0.5 * (lo + hi);
  const double rho0 = rho - sink;
  HostParticles h;
  if (supports == 1) {
    h.add_sphere(1, Vec3{{0.0, 0.0, 0.0}}, big, density);
  } else {
    h.add_sphere(1, Vec3{{-big, 0.0, 0.0}}, big, density);
    h.add_sphere(2, Vec3{{big, 0.0, 0.0}}, big, density);
  }
  for (int k = 0; k < supports; ++k) h.flags[k] = particle_flag::frozen;
  const Vec3 radial{{0.0, std::sin(theta0), std::cos(theta0)}};
  h.add_sphere(supports + 1, rho0 * radial, small, density);
  const double dt = dt_factor * physics::automatic_timestep(material, m, big);
  IntegratorSettings settings;
  settings.gravity = Vec3{{0.0, 0.0, -g}};
  Simulation sim(open_box_state(h, dt), settings);
  std::vector<std::pair<int, int>> pairs;
  std::vector<int> support_ids;
  for (int k = 0; k < supports; ++k) pairs.push_back({supports, k}), support_ids.push_back(k);
  auto params = paper_material(0.5, kFriction);
  params.tangential_update = update;
  auto contacts = std::make_shared<FixedListContacts>(params, fixed_list(supports + 1, pairs));
  // The springs (slot k: the free sphere relative to support k): the sinking −Δρ e_ρ, its part in
  // each contact's tangent plane.
  auto history = Kokkos::create_mirror_view(contacts->forces.tangential_history());
  for (int k = 0; k < supports; ++k) {
    const Vec3 branch = h.position[supports] - h.position[k];
    const Vec3 n = (1.0 / std::sqrt(norm2(branch))) * branch;
    const Vec3 stretch = -sink * (radial - dot(radial, n) * n);
    for (int d = 0; d < 3; ++d) history(k, d) = stretch[d];
  }
  Kokkos::deep_copy(contacts->forces.tangential_history(), history);
  sim.add_module(contacts);
  auto watch = std::make_shared<SeparationWatch>(supports, support_ids);
  sim.add_module(watch);
  sim.setup();
  RollOff out;
  out.steps = sim.run(std::numeric_limits<std::int64_t>::max() / 4);
  out.angle = watch->separation_angle;
  out.expected = rigid_separation_angle(cos_beta, theta0);
  return out;
}

std::string label(double ratio, double theta0) {
  return "size ratio " + std::to_string(ratio) + ", released at " + std::to_string(theta0 / kDegree) + " deg";
}

}  // namespace

TEST(Rolling, GrooveRollOffSeparatesAtTheRigidRollingAngleAtEverySizeRatio) {
  for (double ratio : {1.0, 3.0, 10.0, 50.0})
    for (double theta0_deg : {10.0, 25.0}) {
      const double theta0 = theta0_deg * kDegree;
      const RollOff at_dt = roll_off(2, ratio, theta0, 1.0, physics::TangentialUpdate::time_consistent);
      ASSERT_FALSE(std::isnan(at_dt.angle)) << label(ratio, theta0) << ": never separated (stuck)";
      EXPECT_NEAR(at_dt.angle / kDegree, at_dt.expected / kDegree, 1.0) << label(ratio, theta0);
      RecordProperty("groove_error_deg_ratio_" + std::to_string(static_cast<int>(ratio)) + "_theta0_" +
                         std::to_string(static_cast<int>(theta0_deg)),
                     std::to_string((at_dt.angle - at_dt.expected) / kDegree));
      if (theta0_deg > 10.0) continue;
      // Converging with Δt: halving it moves the angle by far less than the tolerance (LAMMPS
      // 2021's update moved it by 0.6 degree at ratio 1, and sticks from ratio 3 on).
      const RollOff at_half = roll_off(2, ratio, theta0, 0.5, physics::TangentialUpdate::time_consistent);
      EXPECT_NEAR(at_half.angle / kDegree, at_half.expected / kDegree, 1.0) << label(ratio, theta0) << ", dt/2";
      EXPECT_LT(std::fabs(at_half.angle - at_dt.angle) / kDegree, 0.1) << label(ratio, theta0);
    }
}

TEST(Rolling, SingleSphereRollOffSeparatesAtTheRigidRollingAngle) {
  for (double ratio : {1.0, 50.0})
    for (auto update : {physics::TangentialUpdate::time_consistent, physics::TangentialUpdate::lammps2021}) {
      const double theta0 = 10.0 * kDegree;
      const RollOff r = roll_off(1, ratio, theta0, 1.0, update);
      ASSERT_FALSE(std::isnan(r.angle)) << label(ratio, theta0);
      // cos θ_s = (10/17) cos θ0, independently of the groove formula's β = 0 limit. On one
      // contact both updates hold (the defect needs two).
      EXPECT_NEAR(r.angle / kDegree, std::acos(10.0 / 17.0 * std::cos(theta0)) / kDegree, 1.0) << label(ratio, theta0);
    }
}

// The defect the default update removes, kept as a check that the groove test can tell: LAMMPS
// 2021's update holds the sphere past the rigid separation angle, the more the larger the size
// ratio and converging only slowly with Δt (measured at θ0 = 25°: 2.0, 5.0 and 13.2 degrees late at
// ratios 1, 3 and 10; at ratio 10, 8.6 and 6.9 degrees at Δt/2 and Δt/4).
TEST(Rolling, Lammps2021UpdateSticksInTheGrooveAtSizeRatio10) {
  const double theta0 = 25.0 * kDegree;
  const RollOff r = roll_off(2, 10.0, theta0, 1.0, physics::TangentialUpdate::lammps2021);
  EXPECT_TRUE(std::isnan(r.angle) || r.angle > r.expected + 5.0 * kDegree)
      << "separated at " << r.angle / kDegree << " deg, rigid rolling " << r.expected / kDegree;
}

TEST(Rolling, SphereClampedBetweenTwoFrozenSpheresHoldsStillAtSizeRatio50) {
  // A small sphere pressed between two large frozen ones on the x axis (overlap 1e-3 of its
  // radius on each side), gravity along z, tangential to both contacts, well inside the friction
  // cone: each spring must hold m g/2 (by symmetry, with no torque). After the elastic transient
  // (damped: x_γt = 1), a drift over 1e5 steps would be creep.
  const double big = 1e-3, small = big / 50.0, mu = 0.5;
  const double overlap = 1e-3 * small;
  const double m = sphere_mass(small, density);
  const double r_eff = big * small / (big + small);
  const double normal = 4.0 / 3.0 * material.effective_modulus() * std::sqrt(r_eff) * std::pow(overlap, 1.5);
  const double g = 0.5 * mu * normal / m;  // m g / 2 = μ N / 4 on each contact: inside the cone
  HostParticles h;
  h.add_sphere(1, Vec3{{-(big + small - overlap), 0.0, 0.0}}, big, density);
  h.add_sphere(2, Vec3{{big + small - overlap, 0.0, 0.0}}, big, density);
  h.flags[0] = h.flags[1] = particle_flag::frozen;
  h.add_sphere(3, Vec3{{0.0, 0.0, 0.0}}, small, density);
  const double dt = physics::automatic_timestep(material, m, big);
  IntegratorSettings settings;
  settings.gravity = Vec3{{0.0, 0.0, -g}};
  Simulation sim(open_box_state(h, dt), settings);
  sim.add_module(
      std::make_shared<FixedListContacts>(paper_material(0.5, mu, 1.0), fixed_list(3, {{2, 0}, {2, 1}})));
  sim.setup();
  sim.run(20000);  // ~25 periods of the tangential springs: the transient has died out
  const HostParticles mid = sim.state().particles.copy_to_host();
  sim.run(100000);
  const HostParticles end = sim.state().particles.copy_to_host();
  const double k_t = 8.0 * material.effective_shear_modulus() * std::sqrt(r_eff * overlap);
  const double elastic_shift = 0.5 * m * g / k_t;  // each spring's stretch under m g / 2
  EXPECT_LT(std::fabs(end.position[2][2] - mid.position[2][2]), 1e-3 * elastic_shift) << "creep";
  EXPECT_NEAR(end.position[2][2], -elastic_shift, 0.05 * elastic_shift) << "not held by the two springs";
  for (int d = 0; d < 3; ++d) EXPECT_NEAR(end.angular_velocity[2][d], 0.0, 1e-6 * std::sqrt(g / small)) << d;
}
