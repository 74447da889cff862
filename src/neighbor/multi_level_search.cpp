#include "neighbor/multi_level_search.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <utility>

#include "neighbor/pair_traversal.hpp"

namespace polydem::neighbor {

namespace {

//! Count pass: counts candidates and pairs, and keeps the first `capacity` partners of the row in
//! its row of the cache, so that the fill pass copies them instead of walking the stencils again.
struct CountVisitor {
  Kokkos::View<int**, MemSpace> cache;
  int slot;  //!< the row's slot (its row of the cache)
  int capacity;
  long long candidates = 0;
  long long cells = 0;
  long long rows = 0;
  int pairs = 0;
  KOKKOS_INLINE_FUNCTION void row() { ++rows; }
  KOKKOS_INLINE_FUNCTION void cells_within(int n) { cells += n; }
  KOKKOS_INLINE_FUNCTION void candidate() { ++candidates; }
  KOKKOS_INLINE_FUNCTION void pair(int j) {
    if (pairs < capacity) cache(slot, pairs) = j;
    ++pairs;
  }
};

struct FillVisitor {
  Kokkos::View<int*, MemSpace> neighbors;
  int next;
  KOKKOS_INLINE_FUNCTION void row() {}
  KOKKOS_INLINE_FUNCTION void cells_within(int) {}
  KOKKOS_INLINE_FUNCTION void candidate() {}
  KOKKOS_INLINE_FUNCTION void pair(int j) { neighbors(next++) = j; }
};

//! The count pass as a functor: an array reduction of {candidates, cells, rows scanned} (the same
//! code on Kokkos 3.x and 4.x), with pairs per row into `offsets` and the cache.
struct CountPass {
  using value_type = long long[];
  using size_type = int;
  int value_count = 3;
  PairTraversal traversal;
  Kokkos::View<int*, MemSpace> offsets, slot_particle;
  Kokkos::View<int**, MemSpace> cache;
  int capacity;

  KOKKOS_INLINE_FUNCTION void operator()(const int k, long long* sums) const {
    CountVisitor visit{cache, k, capacity};
    traversal.for_each_partner(k, visit);
    offsets(slot_particle(k)) = visit.pairs;
    sums[0] += visit.candidates;
    sums[1] += visit.cells;
    sums[2] += visit.rows;
  }
  KOKKOS_INLINE_FUNCTION void init(long long* sums) const { sums[0] = sums[1] = sums[2] = 0; }
  KOKKOS_INLINE_FUNCTION void join(long long* a, const long long* b) const {
    for (int v = 0; v < 3; ++v) a[v] += b[v];
  }
  // Kokkos 3.x joins through volatile pointers (4.x through the overload above).
  KOKKOS_INLINE_FUNCTION void join(volatile long long* a, const volatile long long* b) const {
    for (int v = 0; v < 3; ++v) a[v] += b[v];
  }
};

//! Smallest and largest radius over owned particles and ghosts.
std::pair<double, double> radius_range(const Particles& particles) {
  return polydem::radius_range(particles, particles.with_ghosts());
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

MultiLevelSearch::MultiLevelSearch(LevelSpec spec, std::string method)
    : spec_(std::move(spec)), method_(std::move(method)) {}

SizeLevels MultiLevelSearch::levels_for(const Particles& particles, double skin, int count) const {
  const auto [r_min, r_max] = radius_range(particles);
  const double s_min = 2.0 * r_min + skin, s_max = 2.0 * r_max + skin;
  if (!spec_.upper_diameters.empty()) return levels_from_diameters(spec_.upper_diameters, skin, s_max);
  return log_spaced_levels(s_min, s_max, count);
}

// Chooses the level count on the configuration at hand by a deterministic cost model rather
// than by timing builds: a timed choice can differ between two runs of the same input, and with
// it the list order, the force summation order and so the trajectory. Cost of a count =
// candidate pairs examined + kAutomaticRowCost candidate-equivalents per stencil row scanned
// (each level adds a stencil walk in a coarser grid for every finer particle; a row is walked as
// one or two slot ranges, so its cost hardly depends on its cells; reading a listed coarse
// level's cell list, cross_level_lists.hpp, is one row). The row cost was fitted on
// the log-diameter packings of perf/neighbor_bench, N = 1e5, one thread (2026-12-14, row-range
// traversal with per-cell radius pruning): the measured fastest count (1 level at ratio 1.2 and
// 10, 3 at 100) needs a value between 17 and 46. The best count depends on the size
// distribution (the paper found 2 to 3 for continuous PSDs; samples with many fines gain from
// more). Counts go from the most levels down, stopping once the cost is more than twice the best.
void MultiLevelSearch::choose_level_count(const Particles& particles, const PeriodicBox& box, double skin,
                                          NeighborList& list) {
  const auto [r_min, r_max] = radius_range(particles);
  const double ratio = (2.0 * r_max + skin) / (2.0 * r_min + skin);
  // One more level per doubling of the size range, at most kAutoMaxLevels.
  const int candidates = std::max(1, std::min(kAutoMaxLevels, 1 + static_cast<int>(std::log2(ratio))));
  auto_costs_.assign(static_cast<std::size_t>(candidates), 0.0);
  double best = std::numeric_limits<double>::max();
  for (int count = candidates; count >= 1; --count) {
    build_with(levels_for(particles, skin, count), particles, box, skin, list);
    const double cost =
        static_cast<double>(stats_.candidates) + kAutomaticRowCost * static_cast<double>(stats_.rows);
    auto_costs_[static_cast<std::size_t>(count - 1)] = cost;
    if (cost < best) {
      best = cost;
      auto_count_ = count;
    }
    if (cost > 2.0 * best) break;
  }
}

Kokkos::View<int*, MemSpace> MultiLevelSearch::locality_order(const Particles& particles, const PeriodicBox& box,
                                                              double skin) {
  if (particles.ghosts() != 0) throw std::logic_error("locality_order: drop the ghosts first");
  if (particles.size() == 0) return Kokkos::View<int*, MemSpace>("neighbor::order", 0);
  const int count = spec_.count > 0 ? spec_.count : (auto_count_ > 0 ? auto_count_ : 1);
  // Before the automatic choice has run, order by a single level: still cell-local.
  levels_ = levels_for(particles, skin, count);
  bin_particles(particles, box, skin, levels_, spec_.subdivision, grids_, bins_);
  Kokkos::View<int*, MemSpace> order(Kokkos::ViewAllocateWithoutInitializing("neighbor::order"),
                                     particles.size());
  Kokkos::deep_copy(order, bins_.slot_particle);
  return order;
}

void MultiLevelSearch::release_scratch() {
  bins_ = CellBins();
  row_cache_ = Kokkos::View<int**, MemSpace>();
}

void MultiLevelSearch::build(const Particles& particles, const PeriodicBox& box, double skin, NeighborList& list) {
  Kokkos::fence();
  const auto start = std::chrono::steady_clock::now();
  if (particles.with_ghosts() == 0) {
    list.offsets = Kokkos::View<int*, MemSpace>("neighbor::offsets", 1);
    list.neighbors = Kokkos::View<int*, MemSpace>("neighbor::neighbors", 0);
    list.count = 0;
    list.cutoff_skin = skin;
    stats_ = NeighborStats{0, 0, 0, stats_.builds + 1, 0, 0.0};
    return;
  }
  require_box_fits(box, largest_cutoff(particles, skin));
  if (spec_.count == 0 && spec_.upper_diameters.empty() && auto_count_ == 0)
    choose_level_count(particles, box, skin, list);
  const int count = spec_.count > 0 ? spec_.count : auto_count_;
  build_with(levels_for(particles, skin, count), particles, box, skin, list);
  Kokkos::fence();
  stats_.build_seconds = seconds_since(start);
  stats_.builds += 1;
}

void MultiLevelSearch::build_with(const SizeLevels& levels, const Particles& particles, const PeriodicBox& box,
                                  double skin, NeighborList& list) {
  const int n = particles.with_ghosts();  // rows: owned particles and ghosts
  levels_ = levels;
  bin_particles(particles, box, skin, levels_, spec_.subdivision, grids_, bins_);
  make_stencils(grids_, stencils_);
  build_cross_level_lists(grids_, stencils_, bins_, box, skin, spec_.cross_level_lists, cross_lists_);
  const PairTraversal traversal(grids_, stencils_, bins_, cross_lists_, box, skin, particles, spec_.prune);

  // Count pass: pairs per row (row = particle index) and candidates examined; the first
  // cache_capacity_ partners of every row go to the cache (slot order).
  if (list.offsets.extent(0) != static_cast<std::size_t>(n) + 1)
    list.offsets = Kokkos::View<int*, MemSpace>("neighbor::offsets", n + 1);
  if (row_cache_.extent(0) != static_cast<std::size_t>(n) ||
      row_cache_.extent(1) != static_cast<std::size_t>(cache_capacity_))
    row_cache_ = Kokkos::View<int**, MemSpace>(Kokkos::ViewAllocateWithoutInitializing("neighbor::row_cache"), n,
                                               cache_capacity_);
  const auto offsets = list.offsets;
  const auto slot_particle = bins_.slot_particle;
  const auto cache = row_cache_;
  const int capacity = cache_capacity_;
  long long sums[3] = {0, 0, 0};
  Kokkos::parallel_reduce("neighbor::count_pairs", Kokkos::RangePolicy<ExecSpace>(0, n),
                          CountPass{3, traversal, offsets, slot_particle, cache, capacity}, sums);
  const long long candidates = sums[0];
  const int pairs = counts_to_offsets(offsets);

  // Fill pass: rows that fitted in the cache are copied from it; the others walk the stencils
  // again (the same traversal, so the same partners in the same order).
  if (list.neighbors.extent(0) != static_cast<std::size_t>(pairs))
    list.neighbors = Kokkos::View<int*, MemSpace>(Kokkos::ViewAllocateWithoutInitializing("neighbor::neighbors"), pairs);
  const auto neighbors = list.neighbors;
  Kokkos::parallel_for(
      "neighbor::fill_pairs", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int k) {
        const int i = slot_particle(k);
        const int begin = offsets(i), count = offsets(i + 1) - begin;
        if (count <= capacity) {
          for (int c = 0; c < count; ++c) neighbors(begin + c) = cache(k, c);
        } else {
          FillVisitor visit{neighbors, begin};
          traversal.for_each_partner(k, visit);
        }
      });
  list.count = n;
  list.cutoff_skin = skin;

  stats_.candidates = candidates;
  stats_.cells = sums[1];
  stats_.rows = sums[2];
  stats_.pairs = pairs;
  stats_.levels = levels_.count();
  stats_.memory_bytes = bins_.memory_bytes() + cross_lists_.memory_bytes() + row_cache_.span() * sizeof(int) +
                        (list.offsets.span() + list.neighbors.span()) * sizeof(int);
  // Room for about twice the mean row at the next build (the list changes little between builds).
  const int mean_row = n > 0 ? (pairs + n - 1) / n : 0;
  cache_capacity_ = std::max(kMinCacheCapacity, std::min(kMaxCacheCapacity, 2 * mean_row + 2));
}

std::vector<LevelSummary> MultiLevelSearch::level_summaries() const {
  std::vector<LevelSummary> rows = summarize(levels_, grids_);
  for (std::size_t L = 0; L < rows.size(); ++L) rows[L].listed_entries = cross_lists_.level_entries[L];
  return rows;
}

void MultiLevelSearch::print_levels(std::ostream& out) const {
  out << "neighbor search '" << method_ << "': " << levels_.count() << " level(s)";
  if (!auto_costs_.empty()) {
    out << ", chosen automatically by cost (candidates + " << kAutomaticRowCost << " x rows scanned)";
    char cell[64];
    for (std::size_t c = 0; c < auto_costs_.size(); ++c) {
      if (auto_costs_[c] == 0.0) continue;  // not tried: the descent stopped above it
      std::snprintf(cell, sizeof cell, " %zu:%.3g", c + 1, auto_costs_[c]);
      out << cell;
    }
  }
  out << "\n";
  neighbor::print_levels(out, level_summaries());
}

}  // namespace polydem::neighbor
