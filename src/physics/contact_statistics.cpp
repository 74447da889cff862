#include "physics/contact_statistics.hpp"

#include <stdexcept>

namespace polydem::physics {

namespace {

constexpr int contact_sum_count = 1 + 9 + 9 + 3;
constexpr int stress_sum_count = 9 + 1;

//! k_c |l_c|² of one contact: k_c = 3/2 · (4/3) E* a the Hertz tangent stiffness, a = sqrt(R* δ).
KOKKOS_INLINE_FUNCTION double hertz_stiffness_branch2(double normal_modulus, double ri, double rj, double overlap,
                                                      double distance) {
  const double r_eff = ri * rj / (ri + rj);
  return 1.5 * normal_modulus * math::sqrt(r_eff * overlap) * distance * distance;
}

//! The contacts of one list row, with what every sum over contacts needs: the branch vector of
//! the force pass (bit for bit), its length, the overlap, both radii and the slot's force.
struct ContactRows {
  Particles particles;
  PeriodicBox box;
  Kokkos::View<int*, MemSpace> offsets, neighbors;
  SlotVectorView slot_force;

  template <class Visit>
  KOKKOS_INLINE_FUNCTION void each_contact(const int i, Visit&& visit) const {
    const MinimumImage image(box);
    const Vec3 xi = load3(particles.position, i);
    const double ri = particles.radius(i);
    for (int s = offsets(i); s < offsets(i + 1); ++s) {
      const int j = neighbors(s);
      const Vec3 branch = image(xi - load3(particles.position, j));
      const double distance = math::sqrt(norm2(branch));
      const double rj = particles.radius(j);
      const double overlap = ri + rj - distance;
      if (overlap <= 0.0) continue;
      visit(load3(slot_force, s), branch, distance, overlap, ri, rj);
    }
  }
};

//! Array reduction over list rows (the form of reducer shared by Kokkos 3.4 and 4.x) of the
//! per-contact terms `Terms::add` writes. A row's sums stay in locals, added to the thread's sums
//! once per row: through `sum` every term would be a load and a store (the compiler cannot keep
//! them in registers across the views' loads).
template <int Count, class Terms>
struct RowReduction {
  using value_type = double[];
  int value_count = Count;
  ContactRows rows;
  double normal_modulus;

  KOKKOS_INLINE_FUNCTION void operator()(const int i, double* sum) const {
    double row[Count] = {};
    const double modulus = normal_modulus;
    rows.each_contact(i, [&](const Vec3& f, const Vec3& branch, double distance, double overlap, double ri,
                             double rj) { Terms::add(row, f, branch, distance, overlap, ri, rj, modulus); });
    for (int k = 0; k < Count; ++k) sum[k] += row[k];
  }
  KOKKOS_INLINE_FUNCTION void init(double* sum) const {
    for (int k = 0; k < Count; ++k) sum[k] = 0.0;
  }
  // Kokkos 3.4 joins through volatile references, 4.x without: both overloads.
  KOKKOS_INLINE_FUNCTION void join(double* dst, const double* src) const {
    for (int k = 0; k < Count; ++k) dst[k] += src[k];
  }
  KOKKOS_INLINE_FUNCTION void join(volatile double* dst, const volatile double* src) const {
    for (int k = 0; k < Count; ++k) dst[k] += src[k];
  }
};

//! ContactSums' terms: count, Σ f ⊗ l, fabric Σ n ⊗ n, Σ |f_n|, Σ |f|, affine stiffness.
struct ContactSumTerms {
  KOKKOS_INLINE_FUNCTION static void add(double* row, const Vec3& f, const Vec3& branch, double distance,
                                         double overlap, double ri, double rj, double modulus) {
    const Vec3 n = (1.0 / distance) * branch;
    row[0] += 1.0;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        row[1 + 3 * a + b] += f[a] * branch[b];
        row[10 + 3 * a + b] += n[a] * n[b];
      }
    row[19] += math::fabs(dot(f, n));
    row[20] += math::sqrt(norm2(f));
    row[21] += hertz_stiffness_branch2(modulus, ri, rj, overlap, distance);
  }
};

//! The servo's part of them (the same terms, so the same values up to sum order).
struct StressSumTerms {
  KOKKOS_INLINE_FUNCTION static void add(double* row, const Vec3& f, const Vec3& branch, double distance,
                                         double overlap, double ri, double rj, double modulus) {
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) row[3 * a + b] += f[a] * branch[b];
    row[9] += hertz_stiffness_branch2(modulus, ri, rj, overlap, distance);
  }
};

template <int Count, class Terms>
void reduce_rows(const ContactForces& forces, const Particles& particles, const PeriodicBox& box, const char* label,
                 double (&sum)[Count]) {
  RowReduction<Count, Terms> f;
  f.rows = ContactRows{particles, box, forces.list().offsets, forces.list().neighbors, forces.slot_force()};
  f.normal_modulus = forces.params().normal_modulus;
  Kokkos::parallel_reduce(label, Kokkos::RangePolicy<ExecSpace>(0, forces.list().count), f, sum);
}

constexpr int connectivity_count = 8;

struct ConnectivityFunctor {
  using value_type = double[];
  int value_count = connectivity_count;
  Kokkos::View<int*, MemSpace> counts;
  Particles particles;

  KOKKOS_INLINE_FUNCTION void operator()(const int i, double* sum) const {
    const int c = counts(i);
    const double r = particles.radius(i);
    const double volume = 4.0 / 3.0 * 3.14159265358979323846 * r * r * r;
    sum[0] += 1.0;
    sum[1] += c == 0;
    sum[2] += c == 1;
    sum[3] += c >= 2;
    sum[4] += c >= 4;
    if (c > 0) sum[5] += math::sqrt(norm2(load3(particles.force, i)));
    if (c >= 2) {
      sum[6] += volume;
      sum[7] += volume * 2.0 * r;
    }
  }
  KOKKOS_INLINE_FUNCTION void init(double* sum) const {
    for (int k = 0; k < connectivity_count; ++k) sum[k] = 0.0;
  }
  // Kokkos 3.4 joins through volatile references, 4.x without: both overloads.
  KOKKOS_INLINE_FUNCTION void join(double* dst, const double* src) const {
    for (int k = 0; k < connectivity_count; ++k) dst[k] += src[k];
  }
  KOKKOS_INLINE_FUNCTION void join(volatile double* dst, const volatile double* src) const {
    for (int k = 0; k < connectivity_count; ++k) dst[k] += src[k];
  }
};

}  // namespace

ContactSums contact_sums(const ContactForces& forces, const Particles& particles, const PeriodicBox& box) {
  if (!forces.slot_forces_kept())
    throw std::logic_error(
        "contact_sums: the last contact pass was told not to keep its per-contact forces "
        "(ContactForces::compute with keep_slot_forces = false)");
  double sum[contact_sum_count] = {};
  reduce_rows<contact_sum_count, ContactSumTerms>(forces, particles, box, "polydem::contact_sums", sum);
  ContactSums out;
  out.contacts = sum[0];
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      out.force_branch[a][b] = sum[1 + 3 * a + b];
      out.normal_normal[a][b] = sum[10 + 3 * a + b];
    }
  out.normal_force = sum[19];
  out.force = sum[20];
  out.stiffness_branch2 = sum[21];
  return out;
}

StressSums stress_sums(const ContactForces& forces, const Particles& particles, const PeriodicBox& box) {
  if (!forces.slot_forces_kept())
    throw std::logic_error(
        "stress_sums: the last contact pass was told not to keep its per-contact forces "
        "(ContactForces::compute with keep_slot_forces = false)");
  double sum[stress_sum_count] = {};
  reduce_rows<stress_sum_count, StressSumTerms>(forces, particles, box, "polydem::stress_sums", sum);
  StressSums out;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) out.force_branch[a][b] = sum[3 * a + b];
  out.stiffness_branch2 = sum[9];
  return out;
}

Kokkos::View<double*, MemSpace> normal_force_magnitudes(const ContactRecords& records) {
  Kokkos::View<double*, MemSpace> magnitude("polydem::normal_force_magnitude", records.count);
  const auto normal = records.normal_force;
  const auto branch = records.branch;
  Kokkos::parallel_for(
      "polydem::normal_force_magnitudes", Kokkos::RangePolicy<ExecSpace>(0, records.count), KOKKOS_LAMBDA(const int k) {
        const Vec3 l = load3(branch, k);
        magnitude(k) = dot(load3(normal, k), l) / math::sqrt(norm2(l));
      });
  return magnitude;
}

ConnectivitySums connectivity_sums(const Kokkos::View<int*, MemSpace>& contact_counts, const Particles& particles) {
  ConnectivityFunctor f;
  f.counts = contact_counts;
  f.particles = particles;
  double sum[connectivity_count] = {};
  Kokkos::parallel_reduce("polydem::connectivity_sums", Kokkos::RangePolicy<ExecSpace>(0, particles.size()), f, sum);
  ConnectivitySums out;
  out.particles = sum[0];
  out.with_0 = sum[1];
  out.with_1 = sum[2];
  out.at_least_2 = sum[3];
  out.at_least_4 = sum[4];
  out.net_force = sum[5];
  out.volume_at_least_2 = sum[6];
  out.volume_diameter_at_least_2 = sum[7];
  return out;
}

}  // namespace polydem::physics
