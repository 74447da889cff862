#include "neighbor/cross_level_lists.hpp"

namespace polydem::neighbor {

namespace {

//! Calls list(bucket, code) for every cell of L's grid (L = the slot's level) in which the coarse
//! particle at slot m is listed, with the periodic image a finer particle there sees it at.
struct ListedCells {
  LevelGrids grids;
  StencilTable stencils;
  PeriodicBox box;
  Kokkos::Array<double, kMaxLevels> finer_radius;  //!< largest radius below each level
  double skin;

  template <class Visit>
  KOKKOS_INLINE_FUNCTION void for_each(const Vec3& x, const double r, const int L, Visit&& list) const {
    const GridGeometry& g = grids.level[L];
    const LevelStencil& st = stencils.level[L];
    const int sub = g.sub;
    int cell[3];
    for (int d = 0; d < 3; ++d) cell[d] = g.coordinate(x[d], d);
    double gap2[3][2 * kMaxSubdivision + 1];
    stencil_gaps(g, st, x, cell, gap2);
    // (1 + 1e-9): rounding of the gaps must never drop a cell within reach.
    const double reach = (r + finer_radius[L] + skin) * (1.0 + 1.0e-9);
    const double reach2 = reach * reach;
    for (int oz = st.lo[2]; oz <= st.hi[2]; ++oz)
      for (int oy = st.lo[1]; oy <= st.hi[1]; ++oy)
        for (int ox = st.lo[0]; ox <= st.hi[0]; ++ox) {
          const int o[3] = {ox, oy, oz};
          // The cell t = cell - o sees this particle at offset o; its box is as far from x as
          // the cell at offset -o is (along a deduplicated side the gaps are symmetric).
          double gap = 0.0;
          for (int d = 0; d < 3; ++d) gap += gap2[d][(st.full[d] ? -o[d] : o[d]) + sub];
          if (gap >= reach2) continue;
          int t[3], s[3];
          for (int d = 0; d < 3; ++d) {
            // Periodic; along a deduplicated side the offsets 0 .. cells - 1 reach every cell once.
            t[d] = cell[d] - o[d];
            if (t[d] < 0) t[d] += g.cells[d];
            if (t[d] >= g.cells[d]) t[d] -= g.cells[d];
            int c;
            double shift;
            stencil_neighbour(g, st, box, d, t[d], o[d], c, shift);
            s[d] = shift < 0.0 ? -1 : (shift > 0.0 ? 1 : 0);
          }
          list(g.bucket(g.key(t[0], t[1], t[2])), image_code(s));
        }
  }
};

}  // namespace

std::size_t CrossLevelLists::memory_bytes() const { return bytes_of(start) + bytes_of(slot) + bytes_of(image); }

void build_cross_level_lists(const LevelGrids& grids, const StencilTable& stencils, const CellBins& bins,
                             const PeriodicBox& box, const double skin, const bool enabled, CrossLevelLists& lists) {
  ListedCells cells{grids, stencils, box, {}, skin};
  lists.listed = {};
  for (long long& e : lists.level_entries) e = 0;
  long long finer_particles = 0;
  double finer_radius = 0.0;
  bool any = false;
  for (int L = 0; L < grids.count; ++L) {
    const GridGeometry& g = grids.level[L];
    cells.finer_radius[L] = finer_radius;
    long long stencil_cells = 1;
    for (int d = 0; d < 3; ++d) stencil_cells *= stencils.level[L].hi[d] - stencils.level[L].lo[d] + 1;
    const bool listed = enabled && L > 0 && g.particles > 0 && g.dense && finer_particles > 0 &&
                        static_cast<long long>(g.particles) * stencil_cells <= kListedCellsPerFinerParticle * finer_particles;
    lists.listed[L] = listed ? 1 : 0;
    any = any || listed;
    finer_particles += g.particles;
    if (g.particles > 0) finer_radius = math::fmax(finer_radius, g.max_radius);
  }
  if (!any) return;

  const std::size_t buckets = static_cast<std::size_t>(grids.total_buckets);
  if (lists.start.extent(0) != buckets + 1) lists.start = Kokkos::View<int*, MemSpace>("neighbor::list_start", buckets + 1);
  const auto start = lists.start;
  Kokkos::deep_copy(start, 0);
  const auto listed = lists.listed;
  const auto slot_level = bins.slot_level;
  const auto slot_position = bins.slot_position;
  const auto slot_radius = bins.slot_radius;
  const int n = static_cast<int>(slot_level.extent(0));

  // Count per cell, inclusive scan (ends), fill downwards from the ends (ends become starts),
  // as the binning does; then sort each cell's entries by slot.
  Kokkos::parallel_for(
      "neighbor::list_count", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int m) {
        const int L = slot_level(m);
        if (!listed[L]) return;
        cells.for_each(load3(slot_position, m), slot_radius(m), L,
                       [&](const long long bucket, int) { Kokkos::atomic_fetch_add(&start(bucket), 1); });
      });
  inclusive_scan_in_place(start);
  // Entries before each level's first bucket (the scan holds bucket ends), and in all.
  const int levels = grids.count;
  if (lists.level_ends.extent(0) != static_cast<std::size_t>(levels) + 1) {
    lists.level_ends = Kokkos::View<int*, MemSpace>("neighbor::list_level_ends", levels + 1);
    lists.level_ends_host = Kokkos::create_mirror_view(lists.level_ends);
  }
  const auto before = lists.level_ends;
  const LevelGrids g = grids;
  Kokkos::parallel_for(
      "neighbor::list_level_ends", Kokkos::RangePolicy<ExecSpace>(0, levels + 1), KOKKOS_LAMBDA(const int L) {
        const long long first = L < levels ? g.level[L].bucket_offset : static_cast<long long>(buckets);
        before(L) = first == 0 ? 0 : start(first - 1);
      });
  const auto before_host = lists.level_ends_host;
  Kokkos::deep_copy(before_host, before);
  for (int L = 0; L < levels; ++L) lists.level_entries[L] = before_host(L + 1) - before_host(L);
  const int total = before_host(levels);
  if (lists.slot.extent(0) < static_cast<std::size_t>(total)) {
    lists.slot = Kokkos::View<int*, MemSpace>(Kokkos::ViewAllocateWithoutInitializing("neighbor::list_slot"), total);
    lists.image =
        Kokkos::View<unsigned char*, MemSpace>(Kokkos::ViewAllocateWithoutInitializing("neighbor::list_image"), total);
  }
  const auto slot = lists.slot;
  const auto image = lists.image;
  Kokkos::parallel_for(
      "neighbor::list_fill", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int r) {
        const int m = n - 1 - r;
        const int L = slot_level(m);
        if (!listed[L]) return;
        cells.for_each(load3(slot_position, m), slot_radius(m), L, [&](const long long bucket, const int code) {
          const int e = Kokkos::atomic_fetch_sub(&start(bucket), 1) - 1;
          slot(e) = m;
          image(e) = static_cast<unsigned char>(code);
        });
      });
  Kokkos::parallel_for(
      "neighbor::list_order", Kokkos::RangePolicy<ExecSpace>(0, static_cast<int>(buckets)),
      KOKKOS_LAMBDA(const int bucket) {
        const int first = start(bucket), last = start(bucket + 1);
        for (int e = first + 1; e < last; ++e) {
          const int m = slot(e);
          const unsigned char code = image(e);
          int q = e - 1;
          while (q >= first && slot(q) > m) {
            slot(q + 1) = slot(q);
            image(q + 1) = image(q);
            --q;
          }
          slot(q + 1) = m;
          image(q + 1) = code;
        }
      });
}

}  // namespace polydem::neighbor
