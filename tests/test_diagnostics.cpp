// Stress, coordination and rattler measures on hand-built contact networks, against values
// worked out by hand; and the isotropic servo reaching and holding its target on a small sample.
#include <gtest/gtest.h>

#include <cmath>

#include "analysis/diagnostics.hpp"
#include "analysis/distributions.hpp"
#include "physics/contact_statistics.hpp"
#include "protocol/sample.hpp"
#include "protocol/stress_servo_module.hpp"
#include "physics/material.hpp"
#include "contact_test_rig.hpp"

using namespace polydem;
using namespace polydem::app;
using namespace polydem::testing;

namespace {

const physics::ElasticMaterial material{29e9, 0.2};

double hertz(double r1, double r2, double overlap) {
  const double r_eff = r1 * r2 / (r1 + r2);
  return 4.0 / 3.0 * material.effective_modulus() * std::sqrt(r_eff) * std::pow(overlap, 1.5);
}

struct Network {
  SimulationState state;
  std::shared_ptr<ContactModule> contacts;
};

//! A 3×3×3 simple-cubic lattice of equal spheres in a periodic cell, spacing a in x and y and
//! a_z in z, plus optional extra particles; static (no velocities), forces evaluated once.
Network lattice(double a, double a_z, double r, const std::vector<std::pair<Vec3, double>>& extra = {}) {
  HostParticles h;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) h.add_sphere(static_cast<GlobalId>(h.size() + 1), Vec3{{i * a, j * a, k * a_z}}, r, 2650.0);
  for (const auto& [x, radius] : extra) h.add_sphere(static_cast<GlobalId>(h.size() + 1), x, radius, 2650.0);
  Network n;
  n.state.box.lo = Vec3{{-0.5 * a, -0.5 * a, -0.5 * a_z}};
  n.state.box.length = Vec3{{3 * a, 3 * a, 3 * a_z}};
  n.state.timestep = 1e-9;
  n.state.particles.copy_from_host(h);
  ContactSettings settings;
  settings.method = "brute";
  settings.skin = 0.01 * a;
  settings.max_overlap_ratio = 1.0;
  n.contacts = std::make_shared<ContactModule>(settings, paper_material(0.5, 0.3));
  n.contacts->setup(n.state);
  n.state.particles.zero_forces();
  n.contacts->compute_forces(n.state, ForcePass::setup);
  return n;
}

SizeStatistics sizes_of(const SimulationState& s) { return size_statistics(s.particles.copy_to_host()); }

}  // namespace

TEST(Diagnostics, LatticeStressAndCoordinationMatchHandValues) {
  const double a = 1e-3, a_z = 0.999e-3, r = 0.5005e-3;
  Network n = lattice(a, a_z, r);
  const StrainReference ref{n.state.box.length, n.state.box.volume()};
  const Diagnostics d = measure(n.state, *n.contacts, sizes_of(n.state), ref, 2650.0, false);
  // 27 contacts along each axis; σ_aa = (1/V) Σ f l = 27 F_a l_a / (27 a a a_z).
  const double fx = hertz(r, r, 2 * r - a), fz = hertz(r, r, 2 * r - a_z);
  const double volume = 27 * a * a * a_z;
  const double sxx = 27 * fx * a / volume, szz = 27 * fz * a_z / volume;
  EXPECT_NEAR(d.stress[0][0] / sxx, 1.0, 1e-12);
  EXPECT_NEAR(d.stress[1][1] / sxx, 1.0, 1e-12);
  EXPECT_NEAR(d.stress[2][2] / szz, 1.0, 1e-12);
  EXPECT_NEAR(d.stress[0][1], 0.0, 1e-9 * sxx);
  EXPECT_NEAR(d.p, (2 * sxx + szz) / 3, 1e-9 * sxx);
  EXPECT_NEAR(d.q, szz - sxx, 1e-9 * sxx);
  EXPECT_NEAR(d.principal[0], szz, 1e-9 * szz);
  EXPECT_NEAR(d.principal[2], sxx, 1e-9 * sxx);
  EXPECT_NEAR(d.eta, (szz - sxx) / d.p, 1e-9);
  EXPECT_DOUBLE_EQ(d.contacts, 81.0);
  EXPECT_DOUBLE_EQ(d.coordination, 6.0);
  EXPECT_DOUBLE_EQ(d.mechanical_coordination, 6.0);
  EXPECT_DOUBLE_EQ(d.non_rattler_fraction, 1.0);
  EXPECT_NEAR(d.fabric_deviator, 0.0, 1e-12);  // 1/3 of the normals along each axis
  EXPECT_NEAR(d.unbalanced_force, 0.0, 1e-9);  // every sphere is in balance by symmetry
  EXPECT_NEAR(d.solid_fraction, 27 * 4.0 / 3.0 * M_PI * r * r * r / volume, 1e-12);
  EXPECT_NEAR(d.max_overlap, (2 * r - a_z) / r, 1e-9);
  // Affine stiffness: Σ k l² / (3V) with k = 2 E* sqrt(R* δ) per contact.
  const auto k = [&](double overlap) { return 2.0 * material.effective_modulus() * std::sqrt(0.5 * r * overlap); };
  const double stiffness = (54 * k(2 * r - a) * a * a + 27 * k(2 * r - a_z) * a_z * a_z) / (3 * volume);
  EXPECT_NEAR(d.affine_stiffness / stiffness, 1.0, 1e-9);
}

TEST(Diagnostics, RattlersAreRemovedFromTheMechanicalCoordination) {
  const double a = 1e-3, r = 0.5005e-3, small = 0.05e-3;
  // A: a free small sphere in the void at the centre of one lattice cube (no contact);
  // B: a small sphere touching only the lattice sphere at the origin, along the cube diagonal.
  const Vec3 void_centre{{1.5 * a, 1.5 * a, 1.5 * a}};
  const double reach = r + small - 1e-7;
  const Vec3 diagonal{{1.0 / std::sqrt(3.0), 1.0 / std::sqrt(3.0), 1.0 / std::sqrt(3.0)}};
  Network n = lattice(a, a, r, {{void_centre, small}, {reach * diagonal, small}});
  const StrainReference ref{n.state.box.length, n.state.box.volume()};
  const Diagnostics d = measure(n.state, *n.contacts, sizes_of(n.state), ref, 2650.0, false);
  const double contacts = 81 + 1, particles = 29;
  EXPECT_DOUBLE_EQ(d.contacts, contacts);
  EXPECT_NEAR(d.coordination, 2 * contacts / particles, 1e-14);
  EXPECT_NEAR(d.mechanical_coordination, (2 * contacts - 1) / (particles - 2), 1e-14);  // (2C − N1)/(N − N0 − N1)
  EXPECT_NEAR(d.non_rattler_fraction, 27 / particles, 1e-14);
  // The extra contact adds F l n ⊗ n / V to the lattice stress.
  const double f = hertz(r, small, r + small - reach), volume = 27 * a * a * a;
  const double lattice_xx = 27 * hertz(r, r, 2 * r - a) * a / volume;
  EXPECT_NEAR(d.stress[0][0], lattice_xx + f * reach / 3.0 / volume, 1e-10 * lattice_xx);
  EXPECT_NEAR(d.stress[0][1], f * reach / 3.0 / volume, 1e-10 * lattice_xx);
  EXPECT_GT(d.unbalanced_force, 0.0);
}

namespace {
std::vector<double> normal_forces_of(const Network& n) {
  const auto records = n.contacts->forces().contact_records(n.state.particles, n.state.box);
  const auto magnitudes =
      Kokkos::create_mirror_view_and_copy(HostSpace(), physics::normal_force_magnitudes(records));
  return std::vector<double>(magnitudes.data(), magnitudes.data() + magnitudes.extent(0));
}
std::vector<int> contacts_per_particle(const Network& n) {
  const auto counts = Kokkos::create_mirror_view_and_copy(HostSpace(), n.contacts->contact_counts(n.state));
  return std::vector<int>(counts.data(), counts.data() + n.state.particles.size());
}
}  // namespace

TEST(Diagnostics, ForcePdfAndConnectivityOfALatticeMatchHandCounts) {
  // 54 contacts in x and y at overlap 1 µm, 27 in z at 2 µm: two force values, so the PDF of
  // N/<N> has exactly two occupied bins, and every sphere has 6 contacts.
  const double a = 1e-3, a_z = 0.999e-3, r = 0.5005e-3;
  const Network n = lattice(a, a_z, r);
  const double fx = hertz(r, r, 2 * r - a), fz = hertz(r, r, 2 * r - a_z);
  const double mean = (54 * fx + 27 * fz) / 81;
  const double width = 0.1;
  const ForceHistogram h = normal_force_histogram(normal_forces_of(n), width, MPI_COMM_NULL);
  EXPECT_EQ(h.contacts, 81);
  EXPECT_NEAR(h.mean_normal_force / mean, 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(h.first_edge, 0.0);
  const auto bin_x = static_cast<std::size_t>(std::floor(fx / mean / width));
  const auto bin_z = static_cast<std::size_t>(std::floor(fz / mean / width));
  ASSERT_EQ(h.counts.size(), bin_z + 1);  // the largest force opens the last bin
  double integral = 0.0;
  for (std::size_t k = 0; k < h.counts.size(); ++k) {
    EXPECT_EQ(h.counts[k], k == bin_x ? 54 : k == bin_z ? 27 : 0) << "bin " << k;
    integral += h.pdf(k) * width;
  }
  EXPECT_NEAR(integral, 1.0, 1e-14);
  const std::vector<std::int64_t> c = connectivity_histogram(contacts_per_particle(n), MPI_COMM_NULL);
  ASSERT_EQ(c.size(), 7u);
  EXPECT_EQ(c[6], 27);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(c[k], 0);
}

TEST(Diagnostics, ConnectivityCountsRattlersAndTheExtraContact) {
  // The rattler network: a free sphere (0 contacts), one touching only the origin sphere (1),
  // which then has 7; the other 26 lattice spheres keep 6.
  const double a = 1e-3, r = 0.5005e-3, small = 0.05e-3;
  const double reach = r + small - 1e-7;
  const Vec3 diagonal{{1.0 / std::sqrt(3.0), 1.0 / std::sqrt(3.0), 1.0 / std::sqrt(3.0)}};
  const Network n = lattice(a, a, r, {{Vec3{{1.5 * a, 1.5 * a, 1.5 * a}}, small}, {reach * diagonal, small}});
  const std::vector<std::int64_t> c = connectivity_histogram(contacts_per_particle(n), MPI_COMM_NULL);
  const std::vector<std::int64_t> expected{1, 1, 0, 0, 0, 0, 26, 1};
  EXPECT_EQ(c, expected);
  // Negative and positive forces: bins start at the floor of the smallest N/<N>.
  const ForceHistogram h = normal_force_histogram({-1.0, 1.0, 3.0}, 0.5, MPI_COMM_NULL);  // <N> = 1
  EXPECT_DOUBLE_EQ(h.first_edge, -1.0);
  const std::vector<std::int64_t> bins{1, 0, 0, 0, 1, 0, 0, 0, 1};  // [-1,-0.5) ... [3,3.5)
  EXPECT_EQ(h.counts, bins);
}

TEST(Diagnostics, SizeStatisticsByVolume) {
  HostParticles h;
  // Volumes 1, 8, 27 (diameters 1, 2, 3 units): total 36, half = 18 reached at d = 3.
  for (double d : {1.0, 2.0, 3.0}) h.add_sphere(static_cast<GlobalId>(h.size() + 1), Vec3{{0, 0, 0}}, 0.5 * d, 1.0);
  const SizeStatistics s = size_statistics(h);
  EXPECT_DOUBLE_EQ(s.d_min, 1.0);
  EXPECT_DOUBLE_EQ(s.d_max, 3.0);
  EXPECT_DOUBLE_EQ(s.d50, 3.0);
  EXPECT_NEAR(s.d_volume_mean, (1 * 1 + 8 * 2 + 27 * 3) / 36.0, 1e-15);
}

TEST(StressServo, ControlLawSignsAndLimits) {
  physics::ServoParams p;
  p.target_stress = 1e5;
  const double cap = 10.0, settle = 1.0;
  EXPECT_DOUBLE_EQ(physics::servo_strain_rate(p, 0.0, 0.0, 1.0, cap, settle), -cap);     // loose: the cap
  EXPECT_NEAR(physics::servo_strain_rate(p, 2.5e4, 1e8, 1.0, cap, settle), -(settle + 0.5 * (cap - settle)), 1e-12);
  EXPECT_NEAR(physics::servo_strain_rate(p, 4.9999e4, 1e8, 1.0, cap, settle), -settle, 1e-3);  // continuous at σ_t/2
  EXPECT_GT(physics::servo_strain_rate(p, 2e5, 1e8, 1e-3, cap, settle), 0.0);            // too high: expand
  EXPECT_LT(physics::servo_strain_rate(p, 6e4, 1e8, 1e-3, cap, settle), 0.0);            // too low: compress
  EXPECT_DOUBLE_EQ(physics::servo_strain_rate(p, 1e5, 1e8, 1e-3, cap, settle), 0.0);     // on target: hold
  EXPECT_DOUBLE_EQ(physics::servo_strain_rate(p, 2e5, 1e2, 1e-3, cap, settle), settle);  // never above ε̇_qs
  // Near the target: the larger of Δσ/(K τ) and the band term ε̇_qs Δσ/(band σ_t).
  EXPECT_NEAR(physics::servo_strain_rate(p, 1.01e5, 1e8, 1e-3, cap, settle), settle * 0.01 / p.band, 1e-12);
  EXPECT_NEAR(physics::servo_strain_rate(p, 1.0001e5, 1e4, 1e-3, cap, settle) * 1e4 * 1e-3, 10.0, 1e-9);
}

TEST(StressServo, IsotropicCompressionReachesTargetAndHoldsIt) {
  // A small cloud compressed by the servo to p' = 100 kPa ends at equilibrium within tolerance,
  // then the same servo holds it there while the friction changes (the paper's protocol).
  SampleConfig sample;
  sample.psd = "log-linear";
  sample.size_ratio = 2.0;
  sample.d_max = 1e-3;
  sample.particles = 300;
  sample.seed = 4;
  sample.solid_fraction = 0.3;
  GeneratedSample g = generate_random_cloud(sample, 2650.0);
  SimulationState s;
  s.box = g.box;
  s.particles.copy_from_host(g.particles);
  const double m_min = sphere_mass(0.25e-3, 2650.0);
  s.timestep = physics::automatic_timestep(material, m_min, 0.5e-3);
  Simulation sim(std::move(s), IntegratorSettings{});
  ContactSettings contact;
  contact.method = "multi";
  contact.skin = 0.1 * 0.5e-3;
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
  sim.run(400000);
  ASSERT_TRUE(servo->converged()) << "p = " << servo->last_check().p << " ufr " << servo->last_check().unbalanced_force
                                  << " ke " << servo->last_check().kinetic_energy / (1e5 * sim.state().box.volume());
  const StrainReference ref{sim.state().box.length, sim.state().box.volume()};
  Diagnostics d = measure(sim.state(), *contacts, settings.sizes, ref, 2650.0, false);
  EXPECT_NEAR(d.p, 1e5, 0.01 * 1e5);
  EXPECT_LE(d.unbalanced_force, 0.01);
  EXPECT_GT(d.solid_fraction, 0.55);
  EXPECT_GT(d.mechanical_coordination, 4.0);
  // Friction up, same target: the servo holds p within tolerance at every check.
  contacts->set_friction(0.3);
  auto hold = std::make_shared<IsotropicServo>(settings, contacts);
  sim.clear_modules();
  sim.add_module(contacts);
  sim.add_module(hold);
  sim.setup();
  for (int k = 0; k < 10; ++k) {
    sim.run(1000);
    d = measure(sim.state(), *contacts, settings.sizes, ref, 2650.0, false);
    EXPECT_NEAR(d.p, 1e5, 0.02 * 1e5) << "check " << k;
  }
}
