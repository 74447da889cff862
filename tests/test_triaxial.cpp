// Triaxial loading: the face-centred cubic array of equal spheres against Thornton's closed-form
// strength (Géotechnique 1979), with the spheres spread over two size levels of the multi-level
// search; and the constant-p servo holding the mean stress during shear.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "analysis/diagnostics.hpp"
#include "protocol/sample.hpp"
#include "protocol/stress_servo_module.hpp"
#include "protocol/triaxial_module.hpp"
#include "contact_test_rig.hpp"
#include "physics/contact_statistics.hpp"
#include "physics/material.hpp"

using namespace polydem;
using namespace polydem::app;
using namespace polydem::testing;

namespace {

//! Records the largest σ_zz / σ_xx seen (every few steps).
class PeakRatio : public StepModule {
 public:
  explicit PeakRatio(std::shared_ptr<const ContactModule> c) : contacts_(std::move(c)) {}
  std::string name() const override { return "peak_ratio"; }
  void end_of_step(SimulationState& s) override {
    if (s.step % 50 != 0) return;
    const physics::ContactSums sums = physics::contact_sums(contacts_->forces(), s.particles, s.box);
    const double ratio = sums.force_branch[2][2] / sums.force_branch[0][0];
    peak = std::max(peak, ratio);
    lateral_balance = std::max(lateral_balance, std::fabs(sums.force_branch[1][1] / sums.force_branch[0][0] - 1.0));
  }
  double peak = 0.0, lateral_balance = 0.0;

 private:
  std::shared_ptr<const ContactModule> contacts_;
};

//! Peak σ1/σ3 of a periodic FCC cell (2×2×2 conventional cells, 32 spheres) compressed along a
//! cube axis, the direction along which neighbouring layers are sqrt2 r apart, at constant σ3.
double fcc_peak_ratio(double mu) {
  const double r = 0.5e-3, a = 2.0 * std::sqrt(2.0) * r;
  // Stiff against the confinement: σ3 = 10 kPa gives overlaps of about 1e-4 r (near-rigid).
  const double squeeze = 1.0 - 1e-4;  // lattice spacing relative to touching
  HostParticles h;
  const double basis[4][3] = {{0, 0, 0}, {0, 0.5, 0.5}, {0.5, 0, 0.5}, {0.5, 0.5, 0}};
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k)
        for (const auto& b : basis) {
          const Vec3 x{{(i + b[0]) * a * squeeze, (j + b[1]) * a * squeeze, (k + b[2]) * a * squeeze}};
          // Every other sphere is larger by 1e-9: physically equal, but on another size level.
          const double radius = h.size() % 2 == 0 ? r : r * (1.0 + 1e-9);
          h.add_sphere(static_cast<GlobalId>(h.size() + 1), x, radius, 2650.0);
        }
  SimulationState s;
  s.box.lo = Vec3{{-0.25 * a * squeeze, -0.25 * a * squeeze, -0.25 * a * squeeze}};
  s.box.length = Vec3{{2 * a * squeeze, 2 * a * squeeze, 2 * a * squeeze}};
  s.particles.copy_from_host(h);
  const physics::ElasticMaterial material{29e9, 0.2};
  const double m = sphere_mass(r, 2650.0);
  s.timestep = physics::automatic_timestep(material, m, r);
  Simulation sim(std::move(s), IntegratorSettings{});
  ContactSettings contact;
  contact.method = "multi";
  contact.level_diameters = {2.0 * r * (1.0 + 0.5e-9)};  // two levels
  contact.skin = 0.05 * r;
  auto contacts = std::make_shared<ContactModule>(contact, paper_material(0.5, mu));
  sim.add_module(contacts);
  sim.setup();
  EXPECT_EQ(contacts->search().stats().levels, 2);
  // Confining stress of the squeezed lattice, then axial compression at constant σ3.
  const physics::ContactSums start = physics::contact_sums(contacts->forces(), sim.state().particles, sim.state().box);
  const double sigma3 = start.force_branch[0][0] / sim.state().box.volume();
  TriaxialSettings t;
  t.lateral = "constant_lateral";
  t.lateral_stress = sigma3;
  t.target_pressure = sigma3;
  t.density = 2650.0;
  t.axial_strain_rate = 1e-4 * std::sqrt(sigma3 / 2650.0) / (2 * r);  // I = 1e-4
  t.target_axial_strain = 1.5e-3;
  auto loading = std::make_shared<TriaxialLoading>(t, contacts);
  auto peak = std::make_shared<PeakRatio>(contacts);
  sim.add_module(loading);
  sim.add_module(peak);
  sim.setup();
  sim.run(2'000'000);
  EXPECT_GE(loading->axial_strain(sim.state()), t.target_axial_strain);
  EXPECT_LT(peak->lateral_balance, 0.02);  // axisymmetric: σ_yy = σ_xx
  return peak->peak;
}

}  // namespace

TEST(Triaxial, FaceCentredCubicArrayReachesThorntonStrength) {
  for (double mu : {0.1, 0.3, 0.5}) {
    const double thornton = 2.0 * (1.0 + mu) / (1.0 - mu);
    const double measured = fcc_peak_ratio(mu);
    EXPECT_NEAR(measured / thornton, 1.0, 0.02) << "mu " << mu << ": " << measured << " vs " << thornton;
    RecordProperty("peak_ratio_mu_" + std::to_string(mu), std::to_string(measured));
  }
}

namespace {

//! A small sample prepared as in the paper (cloud, isotropic compression to 100 kPa at μ = 0.15),
//! cached per size ratio so that the tests of this file share it.
struct Prepared {
  SimulationState state;
  SizeStatistics sizes;
};

const Prepared& prepared(double ratio) {
  // Never freed: its Views must not outlive Kokkos::finalize at exit.
  static auto* cache = new std::map<double, Prepared>;
  auto it = cache->find(ratio);
  if (it != cache->end()) return it->second;
  SampleConfig sample;
  sample.psd = "log-linear";
  sample.size_ratio = ratio;
  sample.d_max = 1e-3;
  sample.particles = 400;
  sample.seed = 6;
  sample.solid_fraction = 0.3;
  GeneratedSample g = generate_random_cloud(sample, 2650.0);
  SimulationState s;
  s.box = g.box;
  s.particles.copy_from_host(g.particles);
  const physics::ElasticMaterial material{29e9, 0.2};
  s.timestep = physics::automatic_timestep(material, sphere_mass(0.5e-3 / ratio, 2650.0), 0.5e-3);
  Simulation sim(std::move(s), IntegratorSettings{});
  ContactSettings contact;
  contact.method = "multi";
  contact.skin = 0.1 * 1e-3 / ratio;
  auto contacts = std::make_shared<ContactModule>(contact, paper_material(0.5, 0.15));
  IsotropicServoSettings settings;
  settings.servo.target_stress = 1e5;
  settings.servo.max_inertial_number = 0.2;
  settings.servo.settle_inertial_number = 5e-3;
  settings.density = 2650.0;
  settings.sizes = size_statistics(g.particles);
  auto servo = std::make_shared<IsotropicServo>(settings, contacts);
  sim.add_module(contacts);
  sim.add_module(servo);
  sim.setup();
  sim.run(1'000'000);
  EXPECT_TRUE(servo->converged());
  Prepared p;
  p.state = sim.state();
  p.state.box.strain_rate = Vec3{{0.0, 0.0, 0.0}};
  p.sizes = settings.sizes;
  return cache->emplace(ratio, std::move(p)).first->second;
}

struct ShearResult {
  Diagnostics end;
  ServoQuality quality;
  std::int64_t interval = 0;  //!< steps between servo commands
};

//! Constant-p triaxial shear of a copy of the prepared sample at μ = 0.3 to ε1 = 1 %.
ShearResult shear(double ratio, const std::string& method, double inertial_number,
                  std::int64_t control_interval = 0) {
  const Prepared& p = prepared(ratio);
  SimulationState s = p.state;
  HostParticles copy = s.particles.copy_to_host();  // a deep copy: the cache stays untouched
  s.particles = Particles();
  s.particles.copy_from_host(copy);
  Simulation sim(std::move(s), IntegratorSettings{});
  ContactSettings contact;
  contact.method = method;
  contact.skin = 0.1 * 1e-3 / ratio;
  auto contacts = std::make_shared<ContactModule>(contact, paper_material(0.5, 0.3));
  TriaxialSettings t;
  t.lateral = "constant_p";
  t.target_pressure = 1e5;
  t.density = 2650.0;
  t.axial_strain_rate = inertial_number * std::sqrt(1e5 / 2650.0) / p.sizes.d_max;
  t.target_axial_strain = 0.01;
  t.control_interval = control_interval;
  auto loading = std::make_shared<TriaxialLoading>(t, contacts);
  sim.add_module(contacts);
  sim.add_module(loading);
  sim.setup();
  sim.run(10'000'000);
  const StrainReference ref{sim.state().box.length, sim.state().box.volume()};
  ShearResult r;
  r.end = measure(sim.state(), *contacts, p.sizes, ref, 2650.0, false);
  r.quality = loading->quality();
  r.interval = loading->control_interval();
  EXPECT_GE(loading->axial_strain(sim.state()), 0.01);
  return r;
}

}  // namespace

TEST(Triaxial, MultiAndBinGiveTheSameStressStrainCurve) {
  // Same sample, same physics; only the search (and so the summation order) differs.
  const ShearResult multi = shear(2.0, "multi", 5e-3);
  const ShearResult bin = shear(2.0, "bin", 5e-3);
  EXPECT_GT(multi.end.eta, 0.2);  // it really was sheared
  EXPECT_NEAR(multi.end.eta / bin.end.eta, 1.0, 0.01);
  EXPECT_NEAR(multi.end.coordination / bin.end.coordination, 1.0, 0.01);
}

TEST(Triaxial, ConstantMeanStressServoHoldsPDuringShearAtTwoSizeRatios) {
  for (double ratio : {2.0, 4.0}) {
    const ShearResult r = shear(ratio, "multi", 5e-3);  // the paper's fastest rate
    // At the paper's fastest rate (I = 5e-3) on 400 particles; measured rms 0.8 to 1.2 %, max
    // 1.8 to 2.7 %. (At I = 1e-3, the target rate, the demo measures rms 0.17 %.)
    EXPECT_LT(r.quality.rms(), 0.015) << "ratio " << ratio;
    EXPECT_LT(r.quality.max_error, 0.05) << "ratio " << ratio;
    EXPECT_NEAR(r.end.p, 1e5, 0.04e5) << "ratio " << ratio;
    RecordProperty("servo_rms_ratio_" + std::to_string(static_cast<int>(ratio)), std::to_string(r.quality.rms()));
    RecordProperty("servo_max_ratio_" + std::to_string(static_cast<int>(ratio)), std::to_string(r.quality.max_error));
  }
}

TEST(Triaxial, ServoStressSumsAreTheLoveWeberSumOverTheContacts) {
  // The servo's lean reduction against the sum written out over the contact records (force on
  // i times the branch vector from j to i) and against the diagnostics' full reduction.
  const Prepared& p = prepared(2.0);
  SimulationState s = p.state;
  HostParticles copy = s.particles.copy_to_host();
  s.particles = Particles();
  s.particles.copy_from_host(copy);
  Simulation sim(std::move(s), IntegratorSettings{});
  ContactSettings contact;
  contact.method = "multi";
  contact.skin = 0.1 * 1e-3 / 2.0;
  auto contacts = std::make_shared<ContactModule>(contact, paper_material(0.5, 0.3));
  sim.add_module(contacts);
  sim.setup();
  sim.run(50);  // tangential forces too
  // A set-up pass at the end state: the slot forces and the records then evaluate the law at the
  // same velocities (a step's pass sees the half-step ones).
  sim.setup();
  const SimulationState& st = sim.state();
  const physics::StressSums lean = physics::stress_sums(contacts->forces(), st.particles, st.box);
  const physics::ContactSums full = physics::contact_sums(contacts->forces(), st.particles, st.box);
  const physics::ContactRecords records = contacts->forces().contact_records(st.particles, st.box);
  const auto fn = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), records.normal_force);
  const auto ft = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), records.tangential_force);
  const auto l = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), records.branch);
  ASSERT_GT(records.count, 300);
  double written_out[3][3] = {};
  for (int c = 0; c < records.count; ++c)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) written_out[a][b] += (fn(c, a) + ft(c, a)) * l(c, b);
  const double scale = std::fabs(written_out[0][0]) + std::fabs(written_out[1][1]) + std::fabs(written_out[2][2]);
  ASSERT_GT(scale, 0.0);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      EXPECT_NEAR(lean.force_branch[a][b], written_out[a][b], 1e-12 * scale) << a << b;
      EXPECT_NEAR(lean.force_branch[a][b], full.force_branch[a][b], 1e-12 * scale) << a << b;
    }
  // The affine stiffness written out: k = 3/2 · (4/3) E* sqrt(R* δ) per contact (dF/dδ of Hertz's
  // F = (4/3) E* sqrt(R*) δ^1.5; normal_modulus is (4/3) E*), times |l|².
  const auto ci = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), records.i);
  const auto cj = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), records.j);
  const auto overlap = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), records.overlap);
  const auto radius = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), st.particles.radius);
  double stiffness = 0.0;
  for (int c = 0; c < records.count; ++c) {
    const double r_eff = radius(ci(c)) * radius(cj(c)) / (radius(ci(c)) + radius(cj(c)));
    const double l2 = l(c, 0) * l(c, 0) + l(c, 1) * l(c, 1) + l(c, 2) * l(c, 2);
    stiffness += 1.5 * contacts->forces().params().normal_modulus * std::sqrt(r_eff * overlap(c)) * l2;
  }
  EXPECT_NEAR(lean.stiffness_branch2 / stiffness, 1.0, 1e-12);
  EXPECT_NEAR(lean.stiffness_branch2 / full.stiffness_branch2, 1.0, 1e-12);
  // Per rank summed over the ranks by the module; on one rank, the same numbers.
  const physics::StressSums module_sums = contacts->stress_sums(st);
  EXPECT_EQ(module_sums.force_branch[2][2], lean.force_branch[2][2]);
}

TEST(Triaxial, AutomaticCommandIntervalHoldsPAsCommandsEveryTenStepsDo) {
  // The servo commands every τ/50 steps by default. On this small sample τ is short, so the
  // automatic interval is only a few steps; the quality must match the fixed 10-step schedule
  // (measured: both rms ~1 %) and the shear response must be the same.
  const ShearResult automatic = shear(2.0, "multi", 5e-3);
  const ShearResult every_ten = shear(2.0, "multi", 5e-3, 10);
  // τ/50 here: one wave crossing of this 400-particle cell is ~400 steps (measured interval 8).
  EXPECT_GE(automatic.interval, 4);
  EXPECT_LE(automatic.interval, 16);
  EXPECT_NE(automatic.interval, 10);  // otherwise the comparison tests nothing
  EXPECT_LT(automatic.quality.rms(), 1.5 * every_ten.quality.rms() + 1e-3);
  EXPECT_NEAR(automatic.end.eta / every_ten.end.eta, 1.0, 0.03);
  EXPECT_NEAR(automatic.end.p / every_ten.end.p, 1.0, 0.02);
  RecordProperty("automatic_interval", std::to_string(automatic.interval));
  RecordProperty("rms_automatic", std::to_string(automatic.quality.rms()));
  RecordProperty("rms_every_ten", std::to_string(every_ten.quality.rms()));
}
