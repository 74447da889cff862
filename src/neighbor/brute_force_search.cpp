#include "neighbor/brute_force_search.hpp"

#include <chrono>

namespace polydem::neighbor {

namespace {
//! Pairs with a ghost are kept only where their carrier is owned (see pair_traversal.hpp).
KOKKOS_INLINE_FUNCTION bool stored_here(const ScalarView& radius, const IdView& id, int owned, int i, int j) {
  if (i < owned && j < owned) return true;
  return (carries_pair(radius(i), id(i), radius(j), id(j)) ? i : j) < owned;
}
}  // namespace

Kokkos::View<int*, MemSpace> BruteForceSearch::locality_order(const Particles& particles, const PeriodicBox&,
                                                              double) {
  Kokkos::View<int*, MemSpace> order(Kokkos::ViewAllocateWithoutInitializing("neighbor::order"), particles.size());
  Kokkos::parallel_for(
      "neighbor::identity_order", Kokkos::RangePolicy<ExecSpace>(0, particles.size()),
      KOKKOS_LAMBDA(const int i) { order(i) = i; });
  return order;
}

void BruteForceSearch::build(const Particles& particles, const PeriodicBox& box, double skin, NeighborList& list) {
  Kokkos::fence();
  const auto start = std::chrono::steady_clock::now();
  require_box_fits(box, largest_cutoff(particles, skin));
  const int n = particles.with_ghosts();  // rows: owned particles and ghosts
  const int owned = particles.size();
  const VectorView x = particles.position;
  const ScalarView radius = particles.radius;
  const IdView id = particles.id;

  const PeriodicBox b = box;

  if (list.offsets.extent(0) != static_cast<std::size_t>(n) + 1)
    list.offsets = Kokkos::View<int*, MemSpace>("neighbor::offsets", n + 1);
  const auto offsets = list.offsets;
  Kokkos::parallel_for(
      "neighbor::brute_count", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int i) {
        const Vec3 xi = load3(x, i);
        int found = 0;
        for (int j = i + 1; j < n; ++j) {
          const double cut = radius(i) + radius(j) + skin;
          if (norm2(b.minimum_image(xi - load3(x, j))) < cut * cut && stored_here(radius, id, owned, i, j)) ++found;
        }
        offsets(i) = found;
      });
  const int pairs = counts_to_offsets(offsets);
  if (list.neighbors.extent(0) != static_cast<std::size_t>(pairs))
    list.neighbors = Kokkos::View<int*, MemSpace>(Kokkos::ViewAllocateWithoutInitializing("neighbor::neighbors"), pairs);
  const auto neighbors = list.neighbors;
  Kokkos::parallel_for(
      "neighbor::brute_fill", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int i) {
        const Vec3 xi = load3(x, i);
        int next = offsets(i);
        for (int j = i + 1; j < n; ++j) {
          const double cut = radius(i) + radius(j) + skin;
          if (norm2(b.minimum_image(xi - load3(x, j))) < cut * cut && stored_here(radius, id, owned, i, j)) neighbors(next++) = j;
        }
      });
  list.count = n;
  list.cutoff_skin = skin;
  Kokkos::fence();
  stats_.candidates = static_cast<long long>(n) * (n - 1) / 2;
  stats_.pairs = pairs;
  stats_.memory_bytes = (list.offsets.span() + list.neighbors.span()) * sizeof(int);
  stats_.builds += 1;
  stats_.levels = 1;
  stats_.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void BruteForceSearch::print_levels(std::ostream& out) const {
  out << "neighbor search 'brute': all pairs tested, no levels or cells\n";
}

}  // namespace polydem::neighbor
