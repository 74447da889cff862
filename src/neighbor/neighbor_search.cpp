#include "neighbor/neighbor_search.hpp"

#include <stdexcept>
#include <string>

#include "neighbor/brute_force_search.hpp"
#include "neighbor/multi_level_search.hpp"

namespace polydem::neighbor {

std::unique_ptr<NeighborSearch> make_neighbor_search(const std::string& method, const LevelSpec& levels) {
  if (method == "multi") return std::make_unique<MultiLevelSearch>(levels, "multi");
  if (method == "bin") {
    LevelSpec single;
    single.count = 1;
    single.subdivision = 1;  // the standard link-cell: cells no smaller than the largest cut-off
    single.prune = false;    // and every particle of the 14 half-stencil cells a candidate
    return std::make_unique<MultiLevelSearch>(single, "bin");
  }
  if (method == "brute") return std::make_unique<BruteForceSearch>();
  throw std::invalid_argument("neighbor: unknown method '" + method + "' (multi, bin or brute)");
}

std::unique_ptr<NeighborSearch> make_neighbor_search(const std::string& method, int levels) {
  LevelSpec spec;
  spec.count = levels;
  return make_neighbor_search(method, spec);
}

double largest_cutoff(const Particles& particles, double skin) {
  const ScalarView radius = particles.radius;
  double r_max = 0.0;
  Kokkos::parallel_reduce(
      "neighbor::largest_radius", Kokkos::RangePolicy<ExecSpace>(0, particles.with_ghosts()),
      KOKKOS_LAMBDA(const int i, double& m) { m = math::fmax(m, radius(i)); }, Kokkos::Max<double>(r_max));
  return 2.0 * r_max + skin;
}

void require_box_fits(const PeriodicBox& box, double max_cutoff) {
  for (int d = 0; d < 3; ++d)
    if (box.length[d] < 2.0 * max_cutoff)
      throw std::runtime_error("neighbor: box side " + std::to_string(box.length[d]) + " m along axis " +
                               std::to_string(d) + " is under twice the largest cut-off " +
                               std::to_string(max_cutoff) + " m (2 r_max + skin)");
}

int counts_to_offsets(const Kokkos::View<int*, MemSpace>& counts) {
  const int rows = static_cast<int>(counts.extent(0)) - 1;
  Kokkos::deep_copy(Kokkos::subview(counts, rows), 0);
  Kokkos::parallel_scan(
      "neighbor::offsets_scan", Kokkos::RangePolicy<ExecSpace>(0, rows + 1),
      KOKKOS_LAMBDA(const int i, int& running, const bool final) {
        const int count = counts(i);
        if (final) counts(i) = running;
        running += count;
      });
  int total = 0;
  Kokkos::deep_copy(total, Kokkos::subview(counts, rows));
  return total;
}

}  // namespace polydem::neighbor
