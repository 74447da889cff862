#include "analysis/diagnostics.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "run/rank_reduce.hpp"
#include "analysis/thermo.hpp"
#include "physics/contact_statistics.hpp"

namespace polydem::app {

namespace {
constexpr double pi = 3.14159265358979323846;

//! Σ m v ⊗ v (kinetic stress numerator), one reduction.
struct KineticFunctor {
  using value_type = double[];
  int value_count = 9;
  VectorView velocity;
  ScalarView mass;
  KOKKOS_INLINE_FUNCTION void operator()(const int i, double* sum) const {
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) sum[3 * a + b] += mass(i) * velocity(i, a) * velocity(i, b);
  }
  KOKKOS_INLINE_FUNCTION void init(double* sum) const {
    for (int k = 0; k < 9; ++k) sum[k] = 0.0;
  }
  // Kokkos 3.4 joins through volatile references, 4.x without: both overloads.
  KOKKOS_INLINE_FUNCTION void join(double* dst, const double* src) const {
    for (int k = 0; k < 9; ++k) dst[k] += src[k];
  }
  KOKKOS_INLINE_FUNCTION void join(volatile double* dst, const volatile double* src) const {
    for (int k = 0; k < 9; ++k) dst[k] += src[k];
  }
};

double solid_volume(const Particles& p) {
  auto radius = p.radius;
  double volume = 0.0;
  Kokkos::parallel_reduce(
      "polydem::solid_volume", Kokkos::RangePolicy<ExecSpace>(0, p.size()),
      KOKKOS_LAMBDA(const int i, double& v) { v += 4.0 / 3.0 * pi * radius(i) * radius(i) * radius(i); }, volume);
  return volume;
}
}  // namespace

SizeStatistics size_statistics(const HostParticles& p) {
  SizeStatistics s;
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p.radius[a] < p.radius[b]; });
  double total = 0.0, weighted = 0.0;
  for (std::size_t i : order) {
    const double v = std::pow(p.radius[i], 3);
    total += v;
    weighted += v * 2.0 * p.radius[i];
  }
  s.d_min = 2.0 * p.radius[order.front()];
  s.d_max = 2.0 * p.radius[order.back()];
  s.d_volume_mean = weighted / total;
  double running = 0.0;
  for (std::size_t i : order) {
    running += std::pow(p.radius[i], 3);
    if (running >= 0.5 * total) {
      s.d50 = 2.0 * p.radius[i];
      break;
    }
  }
  return s;
}

Diagnostics measure(const SimulationState& state, const ContactModule& contacts, const SizeStatistics& sizes,
                    const StrainReference& reference, double density, bool kinetic_stress) {
  Diagnostics d;
  const Particles& particles = state.particles;
  const PeriodicBox& box = state.box;
  const double volume = box.volume();
  // Every sum below is this rank's part, completed over the ranks (state.comm).
  const physics::ContactSums sums = contacts.contact_sums(state);
  const auto counts = contacts.contact_counts(state);
  physics::ConnectivitySums conn = physics::connectivity_sums(counts, particles);
  sum_over_ranks(state.comm, conn);

  struct {
    double value[9] = {};
  } kinetic;
  if (kinetic_stress) {
    KineticFunctor k{9, particles.velocity, particles.mass};
    Kokkos::parallel_reduce("polydem::kinetic_stress", Kokkos::RangePolicy<ExecSpace>(0, particles.size()), k,
                            kinetic.value);
    sum_over_ranks(state.comm, kinetic);
  }
  Eigen::Matrix3d sigma;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      sigma(a, b) = (0.5 * (sums.force_branch[a][b] + sums.force_branch[b][a]) + kinetic.value[3 * a + b]) / volume;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) d.stress[a][b] = sigma(a, b);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(sigma, Eigen::EigenvaluesOnly);
  const Eigen::Vector3d ev = eig.eigenvalues();  // ascending
  d.principal[0] = ev(2);
  d.principal[1] = ev(1);
  d.principal[2] = ev(0);
  d.p = sigma.trace() / 3.0;
  d.q = sigma(2, 2) - 0.5 * (sigma(0, 0) + sigma(1, 1));
  const Eigen::Matrix3d deviator = sigma - d.p * Eigen::Matrix3d::Identity();
  d.q_invariant = std::sqrt(1.5 * (deviator.array() * deviator.array()).sum());
  d.eta = d.p != 0.0 ? d.q / d.p : 0.0;

  d.axial_strain = -std::log(box.length[2] / reference.length[2]) + 0.0;  // + 0.0: 0, not -0, at the reference
  d.volumetric_strain = -std::log(volume / reference.volume) + 0.0;
  double solid = solid_volume(particles);
  sum_over_ranks(state.comm, solid);
  d.solid_fraction = solid / volume;
  d.contacts = sums.contacts;
  d.coordination = conn.particles > 0 ? 2.0 * sums.contacts / conn.particles : 0.0;
  const double load_bearing = conn.particles - conn.with_0 - conn.with_1;
  d.mechanical_coordination = load_bearing > 0 ? (2.0 * sums.contacts - conn.with_1) / load_bearing : 0.0;
  d.non_rattler_fraction = conn.particles > 0 ? conn.at_least_4 / conn.particles : 0.0;
  const ThermoValues energy = compute_thermo(particles, state.comm);
  d.kinetic_energy = energy.kinetic_translational + energy.kinetic_rotational;
  const double touching = conn.particles - conn.with_0;
  d.unbalanced_force = (sums.force > 0.0 && touching > 0.0)
                           ? (conn.net_force / touching) / (sums.force / sums.contacts)
                           : 0.0;
  d.max_overlap = contacts.global_check(state).max_overlap_ratio;
  if (sums.contacts > 0) {
    Eigen::Matrix3d fabric;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) fabric(a, b) = sums.normal_normal[a][b] / sums.contacts;
    const Eigen::Matrix3d fabric_dev = fabric - fabric.trace() / 3.0 * Eigen::Matrix3d::Identity();
    d.fabric_deviator = std::sqrt(1.5 * (fabric_dev.array() * fabric_dev.array()).sum());
  }
  d.strain_rate_axial = std::fabs(box.strain_rate[2]);
  d.diameter_bar = conn.volume_at_least_2 > 0 ? conn.volume_diameter_at_least_2 / conn.volume_at_least_2
                                               : sizes.d_volume_mean;
  if (d.p > 0.0) {
    const double scale = d.strain_rate_axial * std::sqrt(density / d.p);
    d.inertial_dmax = scale * sizes.d_max;
    d.inertial_d50 = scale * sizes.d50;
    d.inertial_dbar = scale * d.diameter_bar;
  }
  d.affine_stiffness = sums.stiffness_branch2 / (3.0 * volume);
  return d;
}

const std::vector<std::string>& diagnostic_columns() {
  static const std::vector<std::string> names{
      "eps_1", "eps_v", "sigma_1", "sigma_2", "sigma_3", "sigma_xx", "sigma_yy", "sigma_zz", "p", "q",
      "q_invariant", "eta", "solid_fraction", "contacts", "z", "z_mech", "f_nr", "kinetic_energy",
      "unbalanced_force", "max_overlap", "fabric_deviator", "strain_rate_axial", "i_dmax", "i_d50", "i_dbar"};
  return names;
}

std::vector<double> diagnostic_values(const Diagnostics& d) {
  return {d.axial_strain, d.volumetric_strain, d.principal[0], d.principal[1], d.principal[2], d.stress[0][0],
          d.stress[1][1], d.stress[2][2], d.p, d.q, d.q_invariant, d.eta, d.solid_fraction, d.contacts,
          d.coordination, d.mechanical_coordination, d.non_rattler_fraction, d.kinetic_energy, d.unbalanced_force,
          d.max_overlap, d.fabric_deviator, d.strain_rate_axial, d.inertial_dmax, d.inertial_d50, d.inertial_dbar};
}

}  // namespace polydem::app
