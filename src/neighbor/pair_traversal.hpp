#pragma once
//! The candidate loop of the hierarchical stencil search, shared by the count and fill passes of
//! the list build (so both see exactly the same pairs).
//!
//! For the particle in slot k, at level S: for every level L >= S with particles, locate the
//! particle in L's grid and walk L's stencil (half when L == S, full when L > S), or, where L's
//! cross-level stencil is listed per cell (cross_level_lists.hpp), read its cell's list: one
//! row, whose candidates are the listed coarse particles. A stencil cell
//! is skipped when its box is farther from the particle than the level's reach r_i + R_L + skin
//! (R_L: largest radius at L): no partner there can be within r_i + r_j + skin (with `prune`
//! off, as for "bin", no cell is skipped: the textbook link-cell). Every
//! particle j in the remaining cells is a candidate; it becomes a pair when
//! |minimum_image(x_i − x_j)| < r_i + r_j + skin.
//!
//! The stencil is walked as z planes and y rows in the order of the cells' (z, y, x) offsets: a
//! plane or row whose gap alone is beyond the reach is skipped at once. In a dense grid whose
//! x side is full, a row is one x range: its ends are the outermost offsets within reach (the
//! gaps grow with |offset|, so the cells within reach are contiguous), found without a branch per
//! cell, and the cells of one periodic image follow each other in memory, so the row is scanned
//! as at most two slot ranges (the part wrapped across the boundary first). Hashed grids and
//! deduplicated x sides go cell by cell. The candidates, and their order, are those of a
//! cell-by-cell walk of the stencil in (z, y, x) offset order.
//!
//! With ghosts (particle indices >= owned) a pair is kept only on the rank that owns its
//! carrier (carries_pair: the smaller sphere), so that every pair is stored exactly once over
//! all ranks. A ghost row therefore skips the coarser levels (there it would be the carrier)
//! and keeps only same-level partners that carry the pair and are owned.
#include "core/box.hpp"
#include "neighbor/cell_grid.hpp"
#include "neighbor/cross_level_lists.hpp"
#include "neighbor/stencil.hpp"

namespace polydem::neighbor {

struct PairTraversal {
  LevelGrids grids;
  StencilTable stencils;
  Kokkos::View<int*, MemSpace> bucket_start, slot_particle, slot_level;
  Kokkos::View<float*, MemSpace> bucket_radius;
  Kokkos::View<long long*, MemSpace> slot_key;
  VectorView slot_position;
  ScalarView slot_radius;
  Kokkos::Array<int, kMaxLevels> listed;  //!< CrossLevelLists::listed
  Kokkos::View<int*, MemSpace> list_start, list_slot;
  Kokkos::View<unsigned char*, MemSpace> list_image;
  Kokkos::Array<double, 3 * 27> image_shifts;  //!< shift of image code c along d at 3 c + d
  PeriodicBox box;
  double skin = 0.0;
  bool prune = true;  //!< LevelSpec::prune: false walks every stencil cell (textbook link-cell)
  int owned = 0;  //!< particles [0, owned) are owned, the rest ghosts
  IdView id;      //!< global id by particle index

  PairTraversal(const LevelGrids& g, const StencilTable& s, const CellBins& b, const CrossLevelLists& lists,
                const PeriodicBox& bx, double sk, const Particles& particles, bool prune_cells = true)
      : grids(g), stencils(s), bucket_start(b.bucket_start), slot_particle(b.slot_particle),
        slot_level(b.slot_level), bucket_radius(b.bucket_radius), slot_key(b.slot_key), slot_position(b.slot_position),
        slot_radius(b.slot_radius), listed(lists.listed), list_start(lists.start), list_slot(lists.slot),
        list_image(lists.image), box(bx), skin(sk), prune(prune_cells), owned(particles.size()), id(particles.id) {
    for (int code = 0; code < 27; ++code)
      for (int d = 0; d < 3; ++d) image_shifts[3 * code + d] = image_shift(code, d, box);
  }

  //! What the candidate loop needs to know about the particle whose partners it looks for.
  struct Probe {
    Vec3 x;
    double r;
    int i;  //!< particle index
    bool ghost_row;
    bool few_cells;  //!< the level's grid has a side with under 3 cells: minimum image needed
  };

  //! Calls visit.row() for every stencil row within reach, visit.cells_within(n) for the n cells within
  //! reach in it, visit.candidate() for every candidate and visit.pair(j) (j a particle index)
  //! for every pair of the particle in slot k that this slot owns.
  template <class Visitor>
  KOKKOS_INLINE_FUNCTION void for_each_partner(const int k, Visitor& visit) const {
    Probe p;
    p.x = load3(slot_position, k);
    p.r = slot_radius(k);
    p.i = slot_particle(k);
    p.ghost_row = p.i >= owned;
    const int home = slot_level(k);
    const int last_level = p.ghost_row ? home + 1 : grids.count;
    for (int L = home; L < last_level; ++L) {
      const GridGeometry& g = grids.level[L];
      if (g.particles == 0) continue;
      const LevelStencil& st = stencils.level[L];
      const int sub = g.sub;
      int cell[3];
      for (int d = 0; d < 3; ++d) cell[d] = g.coordinate(p.x[d], d);
      if (L != home && listed[L]) {
        // The level's stencil listed per cell (cross_level_lists.hpp): one list, one row.
        p.few_cells = !st.half;
        visit.row();
        visit.cells_within(1);
        const long long bucket = g.bucket(g.key(cell[0], cell[1], cell[2]));
        const int last = list_start(bucket + 1);
        for (int e = list_start(bucket); e < last; ++e) {
          const int c = 3 * list_image(e);
          candidate(p, list_slot(e), Vec3{{image_shifts[c], image_shifts[c + 1], image_shifts[c + 2]}}, visit);
        }
        continue;
      }
      double gap2[3][2 * kMaxSubdivision + 1];
      p.few_cells = stencil_gaps(g, st, p.x, cell, gap2);
      const double reach = p.r + g.max_radius + skin;
      // Without pruning no gap is beyond reach (1e300 exceeds every squared gap in a box that fits
      // in a double): every plane, row and cell of the stencil is walked.
      const double reach2 = prune ? reach * reach : 1.0e300;
      // Same level: the half stencil (forward cells; in the home cell, later slots only), or with
      // a deduplicated side the whole box with later slots only. Cross level: all.
      const bool half = L == home && st.half;
      const int min_slot_all = (L == home && !st.half) ? k + 1 : 0;
      for (int dz = half ? 0 : st.lo[2]; dz <= st.hi[2]; ++dz) {
        const double gz2 = gap2[2][dz + sub];
        if (gz2 >= reach2) continue;  // the whole plane is beyond reach
        int cz;
        double sz;
        stencil_neighbour(g, st, box, 2, cell[2], dz, cz, sz);
        for (int dy = (half && dz == 0) ? 0 : st.lo[1]; dy <= st.hi[1]; ++dy) {
          const double gy2 = gap2[1][dy + sub];
          // The whole row is beyond reach (rounding cannot make a cell of it nearer: sums of
          // non-negative terms are monotone in every term).
          if (gy2 + gz2 >= reach2) continue;
          int cy;
          double sy;
          stencil_neighbour(g, st, box, 1, cell[1], dy, cy, sy);
          visit.row();
          const bool home_row = half && dz == 0 && dy == 0;
          if (g.dense && st.full[0]) {
            // The row's x range: offsets lo .. hi within reach (the same sums as a cell-by-cell
            // walk, so the same cells), from the home cell on in the home row of a half stencil.
            int lo = 0, hi = 0;
            for (int o = 1; o <= sub; ++o) {
              lo -= ((gap2[0][sub - o] + gy2) + gz2 < reach2) ? 1 : 0;
              hi += ((gap2[0][sub + o] + gy2) + gz2 < reach2) ? 1 : 0;
            }
            if (home_row) lo = 0;
            const int n = g.cells[0];
            const long long row = g.bucket(g.key(0, cy, cz));  // bucket of the row's cell x = 0
            // Drop end cells beyond their own reach r_i + (largest radius in the cell) + skin, or
            // empty (a cell between two kept ones is scanned anyway: its slots lie in the range).
            const double gyz2[2] = {gy2, gz2};
            if (prune) {
              while (lo < hi && beyond(p, row, n, cell[0] + lo, gap2[0][lo + sub], gyz2)) ++lo;
              while (hi > lo && beyond(p, row, n, cell[0] + hi, gap2[0][hi + sub], gyz2)) --hi;
              if (lo == hi && !home_row && beyond(p, row, n, cell[0] + lo, gap2[0][lo + sub], gyz2)) continue;
            }
            visit.cells_within(hi - lo + 1);
            const int c_lo = cell[0] + lo, c_hi = cell[0] + hi;
            // Wrapped part below x = 0 (image shifted by -L), the part inside, wrapped part above.
            if (c_lo < 0)
              scan_range(p, row + c_lo + n, row + (c_hi < 0 ? c_hi : -1) + n, min_slot_all, -box.length[0], sy, sz,
                         visit);
            if (c_hi >= 0 && c_lo < n)
              scan_range(p, row + (c_lo < 0 ? 0 : c_lo), row + (c_hi >= n ? n - 1 : c_hi),
                         home_row ? k + 1 : min_slot_all, 0.0, sy, sz, visit);
            if (c_hi >= n)
              scan_range(p, row + (c_lo > n ? c_lo : n) - n, row + c_hi - n, min_slot_all, box.length[0], sy, sz,
                         visit);
            continue;
          }
          // Hashed grid or deduplicated x side: cell by cell.
          for (int dx = home_row ? 0 : st.lo[0]; dx <= st.hi[0]; ++dx) {
            if ((gap2[0][dx + sub] + gy2) + gz2 >= reach2) continue;
            int cx;
            double sx;
            stencil_neighbour(g, st, box, 0, cell[0], dx, cx, sx);
            const long long key = g.key(cx, cy, cz);
            const long long bucket = g.bucket(key);
            const double cell_reach = p.r + static_cast<double>(bucket_radius(bucket)) + skin;
            if (prune && !(cell_reach > 0.0 && (gap2[0][dx + sub] + gy2) + gz2 < cell_reach * cell_reach)) continue;
            visit.cells_within(1);
            int first = bucket_start(bucket);
            const int last = bucket_start(bucket + 1);
            // Later slots only: in the home cell of a half stencil, or everywhere (min_slot_all).
            const int min_slot = (home_row && dx == 0) ? k + 1 : min_slot_all;
            if (first < min_slot) first = min_slot;
            scan(p, first, last, key, g.dense != 0, Vec3{{sx, sy, sz}}, visit);
          }
        }
      }
    }
  }

  //! Whether the cell at x coordinate c (periodic) of the dense row starting at bucket `row` is
  //! empty or farther (squared gap gx2 + gyz2[0] + gyz2[1]) than r_i + its largest radius + skin.
  KOKKOS_INLINE_FUNCTION bool beyond(const Probe& p, const long long row, const int n, const int c, const double gx2,
                                     const double* gyz2) const {
    const int wrapped = c < 0 ? c + n : (c >= n ? c - n : c);
    const double cell_reach = p.r + static_cast<double>(bucket_radius(row + wrapped)) + skin;
    return !(cell_reach > 0.0 && (gx2 + gyz2[0]) + gyz2[1] < cell_reach * cell_reach);
  }

  //! The candidates in the dense buckets first_bucket .. last_bucket (one row, one image), from
  //! slot min_slot on.
  template <class Visitor>
  KOKKOS_INLINE_FUNCTION void scan_range(const Probe& p, const long long first_bucket, const long long last_bucket,
                                         const int min_slot, const double sx, const double sy, const double sz,
                                         Visitor& visit) const {
    int first = bucket_start(first_bucket);
    const int last = bucket_start(last_bucket + 1);
    if (first < min_slot) first = min_slot;
    scan(p, first, last, 0, true, Vec3{{sx, sy, sz}}, visit);
  }

  //! The candidates in slots [first, last) (of cell `key` only, unless `dense`).
  template <class Visitor>
  KOKKOS_INLINE_FUNCTION void scan(const Probe& p, const int first, const int last, const long long key,
                                   const bool dense, const Vec3& shift, Visitor& visit) const {
    for (int m = first; m < last; ++m) {
      if (!dense && slot_key(m) != key) continue;  // another cell hashed to this bucket
      candidate(p, m, shift, visit);
    }
  }

  //! The candidate in slot m, its periodic image shifted by `shift`.
  template <class Visitor>
  KOKKOS_INLINE_FUNCTION void candidate(const Probe& p, const int m, const Vec3& shift, Visitor& visit) const {
    visit.candidate();
    // x − (x_j + shift) is the minimum image for every pair within reach (cells no smaller
    // than the reach, at least 3 per side), computed with the same operations as
    // PeriodicBox::minimum_image, so both agree to the bit.
    Vec3 dx;
    for (int d = 0; d < 3; ++d) dx[d] = (p.x[d] - slot_position(m, d)) - shift[d];
    if (p.few_cells) dx = box.minimum_image(dx);
    const double cut = p.r + slot_radius(m) + skin;
    if (norm2(dx) >= cut * cut) return;
    const int j = slot_particle(m);
    if (p.ghost_row || j >= owned) {  // kept only where its carrier is owned
      const int carrier = carries_pair(p.r, id(p.i), slot_radius(m), id(j)) ? p.i : j;
      if (carrier >= owned) return;
    }
    visit.pair(j);
  }
};

}  // namespace polydem::neighbor
