#include "neighbor/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace polydem::neighbor {

namespace {

//! Reallocates (without initialising) only when the size changes: builds reuse their scratch.
template <class View>
void ensure_extent(View& view, std::size_t n, const char* label) {
  if (view.extent(0) != n) view = View(Kokkos::ViewAllocateWithoutInitializing(label), n);
}

//! Per-level particle count and largest radius, in one pass that also stores each level.
struct LevelTally {
  int count[kMaxLevels];
  double max_radius[kMaxLevels];
};

struct AssignLevels {
  using value_type = LevelTally;
  ScalarView radius;
  Kokkos::View<int*, MemSpace> level;
  Kokkos::Array<double, kMaxLevels> upper_size;
  int levels;
  double skin;

  KOKKOS_INLINE_FUNCTION void operator()(const int i, value_type& tally) const {
    const double size = 2.0 * radius(i) + skin;
    int L = 0;
    while (L < levels - 1 && size > upper_size[L]) ++L;
    level(i) = L;
    tally.count[L] += 1;
    tally.max_radius[L] = math::fmax(tally.max_radius[L], radius(i));
  }
  KOKKOS_INLINE_FUNCTION void init(value_type& tally) const {
    for (int L = 0; L < kMaxLevels; ++L) {
      tally.count[L] = 0;
      tally.max_radius[L] = 0.0;
    }
  }
  KOKKOS_INLINE_FUNCTION void join(value_type& a, const value_type& b) const {
    for (int L = 0; L < kMaxLevels; ++L) {
      a.count[L] += b.count[L];
      a.max_radius[L] = math::fmax(a.max_radius[L], b.max_radius[L]);
    }
  }
  // Kokkos 3.x reduces through volatile references (4.x through the overload above).
  KOKKOS_INLINE_FUNCTION void join(volatile value_type& a, const volatile value_type& b) const {
    for (int L = 0; L < kMaxLevels; ++L) {
      a.count[L] += b.count[L];
      a.max_radius[L] = math::fmax(a.max_radius[L], b.max_radius[L]);
    }
  }
};

long long next_power_of_two(long long n) {
  long long p = 1;
  while (p < n) p <<= 1;
  return p;
}

//! Cells per dimension: as many as fit with cells no smaller than `size`.
int cells_along(double length, double size) {
  const double n = std::floor(length / size);
  if (n > 1.0e9) throw std::runtime_error("neighbor: more than 1e9 cells along one side of the box");
  return std::max(1, static_cast<int>(n));
}

}  // namespace

std::size_t CellBins::memory_bytes() const {
  return bytes_of(bucket_start) + bytes_of(bucket_radius) + bytes_of(slot_particle) + bytes_of(slot_key) +
         bytes_of(slot_level) + bytes_of(slot_position) + bytes_of(slot_radius) + bytes_of(particle_level) +
         bytes_of(particle_key) + bytes_of(particle_bucket);
}

void bin_particles(const Particles& particles, const PeriodicBox& box, double skin,
                   const SizeLevels& levels, const int subdivision, LevelGrids& grids, CellBins& bins) {
  const int n = particles.with_ghosts();
  if (levels.count() < 1 || levels.count() > kMaxLevels)
    throw std::invalid_argument("neighbor: level count out of range");
  if (subdivision < 0 || subdivision > kMaxSubdivision)
    throw std::invalid_argument("neighbor: subdivision must be 0 (automatic), 1 or 2");
  ensure_extent(bins.particle_level, n, "neighbor::particle_level");
  ensure_extent(bins.particle_key, n, "neighbor::particle_key");
  ensure_extent(bins.particle_bucket, n, "neighbor::particle_bucket");
  ensure_extent(bins.slot_particle, n, "neighbor::slot_particle");
  ensure_extent(bins.slot_key, n, "neighbor::slot_key");
  ensure_extent(bins.slot_level, n, "neighbor::slot_level");
  ensure_extent(bins.slot_radius, n, "neighbor::slot_radius");
  if (bins.slot_position.extent(0) != static_cast<std::size_t>(n))
    bins.slot_position = VectorView(Kokkos::ViewAllocateWithoutInitializing("neighbor::slot_position"), n);

  // 1. Levels and their tallies.
  AssignLevels assign{particles.radius, bins.particle_level, {}, levels.count(), skin};
  for (int L = 0; L < levels.count(); ++L) assign.upper_size[L] = levels.upper_size[L];
  LevelTally tally;
  Kokkos::parallel_reduce("neighbor::assign_levels", Kokkos::RangePolicy<ExecSpace>(0, n), assign, tally);

  // 2. Grid geometry per level (host): cells >= the level's largest interaction size.
  grids = LevelGrids{};
  grids.count = levels.count();
  long long offset = 0;
  for (int L = 0; L < levels.count(); ++L) {
    GridGeometry& g = grids.level[L];
    g.particles = tally.count[L];
    g.max_radius = tally.max_radius[L];
    g.origin = box.lo;
    g.bucket_offset = offset;
    if (g.particles == 0) {
      g.buckets = 0;
      continue;
    }
    const double size = 2.0 * g.max_radius + skin;
    long long total_cells = 1;
    for (int d = 0; d < 3; ++d) {
      g.cells[d] = cells_along(box.length[d], size);
      total_cells *= g.cells[d];
    }
    g.sub = 1;
    if (subdivision != 1) {
      // Sub-cells where the grid has 2 sub + 1 distinct offsets per side, stays dense, and (if
      // automatic) the level has particles enough per full-size cell.
      int sub_cells[3];
      long long total_sub = 1;
      bool fits = true;
      for (int d = 0; d < 3; ++d) {
        sub_cells[d] = cells_along(box.length[d], size / kMaxSubdivision);
        fits = fits && sub_cells[d] >= 2 * kMaxSubdivision + 1;
        total_sub *= sub_cells[d];
      }
      const bool wanted = subdivision == kMaxSubdivision ||
                          static_cast<double>(g.particles) >= kSubCellMinParticlesPerCell * static_cast<double>(total_cells);
      if (fits && wanted && total_sub <= kDenseSubCellsPerParticle * g.particles + 1024) {
        g.sub = kMaxSubdivision;
        for (int d = 0; d < 3; ++d) g.cells[d] = sub_cells[d];
        total_cells = total_sub;
      }
    }
    for (int d = 0; d < 3; ++d) {
      g.cell_length[d] = box.length[d] / g.cells[d];
      g.inverse_cell_length[d] = g.cells[d] / box.length[d];
    }
    g.dense = (g.sub > 1 || total_cells <= kDenseCellsPerParticle * g.particles + 1024) ? 1 : 0;
    g.buckets = g.dense ? total_cells : next_power_of_two(2LL * g.particles);
    offset += g.buckets;
  }
  grids.total_buckets = offset;
  if (offset >= (1LL << 31) - 1) throw std::runtime_error("neighbor: bucket table too large");

  // 3. Cell key and bucket of every particle.
  const LevelGrids g = grids;
  const PeriodicBox b = box;
  const VectorView x = particles.position;
  const auto level = bins.particle_level;
  const auto particle_key = bins.particle_key;
  const auto particle_bucket = bins.particle_bucket;
  Kokkos::parallel_for(
      "neighbor::cell_keys", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int i) {
        const GridGeometry& grid = g.level[level(i)];
        const Vec3 w = b.wrap(load3(x, i));
        const long long key = grid.key(grid.coordinate(w[0], 0), grid.coordinate(w[1], 1),
                                       grid.coordinate(w[2], 2));
        particle_key(i) = key;
        particle_bucket(i) = static_cast<int>(grid.bucket(key));
      });

  // 4. Counting sort: count, inclusive scan (bucket ends), fill downwards (ends become starts).
  const std::size_t buckets = static_cast<std::size_t>(offset);
  ensure_extent(bins.bucket_start, buckets + 1, "neighbor::bucket_start");
  const auto start = bins.bucket_start;
  Kokkos::deep_copy(start, 0);
  Kokkos::parallel_for(
      "neighbor::bucket_count", Kokkos::RangePolicy<ExecSpace>(0, n),
      KOKKOS_LAMBDA(const int i) { Kokkos::atomic_fetch_add(&start(particle_bucket(i)), 1); });
  inclusive_scan_in_place(start);
  const auto slot_particle = bins.slot_particle;
  // Filled from the bucket ends downwards in descending particle order, so that a thread's run
  // of particles lands in ascending order and the insertion sort below has little to move
  // (ascending order here made every bucket come out reversed: quadratic in its size).
  Kokkos::parallel_for(
      "neighbor::bucket_fill", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int r) {
        const int i = n - 1 - r;
        slot_particle(Kokkos::atomic_fetch_sub(&start(particle_bucket(i)), 1) - 1) = i;
      });

  // 5. Order each bucket by (cell key, particle index): buckets hold a few particles, so an
  //    insertion sort per bucket is cheap and makes the slot order independent of the atomics.
  //    And the bucket's largest radius, rounded up (float keeps it at 4 bytes per bucket).
  ensure_extent(bins.bucket_radius, buckets, "neighbor::bucket_radius");
  const auto bucket_radius = bins.bucket_radius;
  const ScalarView radius = particles.radius;
  Kokkos::parallel_for(
      "neighbor::bucket_order", Kokkos::RangePolicy<ExecSpace>(0, static_cast<int>(buckets)),
      KOKKOS_LAMBDA(const int bucket) {
        const int first = start(bucket), last = start(bucket + 1);
        double largest = -1.0;
        for (int m = first; m < last; ++m) largest = math::fmax(largest, radius(slot_particle(m)));
        // float(r (1 + 1e-6)) >= r: the relative rounding error of a float is under 6e-8.
        bucket_radius(bucket) = static_cast<float>(largest > 0.0 ? largest * (1.0 + 1.0e-6) : largest);
        for (int m = first + 1; m < last; ++m) {
          const int p = slot_particle(m);
          const long long key = particle_key(p);
          int q = m - 1;
          while (q >= first && (particle_key(slot_particle(q)) > key ||
                                (particle_key(slot_particle(q)) == key && slot_particle(q) > p))) {
            slot_particle(q + 1) = slot_particle(q);
            --q;
          }
          slot_particle(q + 1) = p;
        }
      });

  // 6. Gather what the pair search reads into slot order (contiguous per cell).
  const auto slot_key = bins.slot_key;
  const auto slot_level = bins.slot_level;
  const auto slot_position = bins.slot_position;
  const auto slot_radius = bins.slot_radius;
  Kokkos::parallel_for(
      "neighbor::slot_gather", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int k) {
        const int i = slot_particle(k);
        slot_key(k) = particle_key(i);
        slot_level(k) = level(i);
        slot_radius(k) = radius(i);
        store3(slot_position, k, b.wrap(load3(x, i)));
      });
}

void inclusive_scan_in_place(const Kokkos::View<int*, MemSpace>& counts) {
  Kokkos::parallel_scan(
      "neighbor::inclusive_scan", Kokkos::RangePolicy<ExecSpace>(0, static_cast<int>(counts.extent(0))),
      KOKKOS_LAMBDA(const int b, int& running, const bool final) {
        running += counts(b);
        if (final) counts(b) = running;
      });
}

std::vector<LevelSummary> summarize(const SizeLevels& levels, const LevelGrids& grids) {
  std::vector<LevelSummary> rows;
  for (int L = 0; L < grids.count; ++L) {
    const GridGeometry& g = grids.level[L];
    LevelSummary s;
    s.upper_size = levels.upper_size[L];
    s.particles = g.particles;
    for (int d = 0; d < 3; ++d) {
      s.cell_length[d] = g.particles ? g.cell_length[d] : 0.0;
      s.cells[d] = g.particles ? g.cells[d] : 0;
    }
    s.dense = g.dense != 0;
    s.buckets = g.buckets;
    s.subdivision = g.sub;
    rows.push_back(s);
  }
  return rows;
}

}  // namespace polydem::neighbor
