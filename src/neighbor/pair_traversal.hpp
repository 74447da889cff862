#pragma once
//! The candidate loop of the hierarchical stencil search, shared by the count and fill passes of
//! the list build (so both see exactly the same pairs).
//!
//! For the particle in slot k, at level S: for every level L >= S with particles, locate the
//! particle in L's grid and walk L's stencil (half when L == S, full when L > S). A stencil cell
//! is skipped when its box is farther from the particle than the level's reach r_i + R_L + skin
//! (R_L: largest radius at L): no partner there can be within r_i + r_j + skin. Every
//! particle j in the remaining cells is a candidate; it becomes a pair when
//! |minimum_image(x_i − x_j)| < r_i + r_j + skin.
//!
//! The stencil is walked as nested z, y, x loops in the order of the cells' (z, y, x) offsets:
//! a plane or row of cells whose gap alone is beyond the reach is skipped at once, and in a dense
//! grid the cells of one row that are neighbours in memory (consecutive x, same periodic image)
//! are scanned as one contiguous range of slots. The candidates, and their order, are those of a
//! cell-by-cell walk of the stencil.
//!
//! With ghosts (particle indices >= owned) a pair is kept only on the rank that owns its
//! carrier (carries_pair: the smaller sphere), so that every pair is stored exactly once over
//! all ranks. A ghost row therefore skips the coarser levels (there it would be the carrier)
//! and keeps only same-level partners that carry the pair and are owned.
#include "core/box.hpp"
#include "neighbor/cell_grid.hpp"
#include "neighbor/stencil.hpp"

namespace polydem::neighbor {

struct PairTraversal {
  LevelGrids grids;
  StencilTable stencils;
  Kokkos::View<int*, MemSpace> bucket_start, slot_particle, slot_level;
  Kokkos::View<long long*, MemSpace> slot_key;
  VectorView slot_position;
  ScalarView slot_radius;
  PeriodicBox box;
  double skin = 0.0;
  int owned = 0;  //!< particles [0, owned) are owned, the rest ghosts
  IdView id;      //!< global id by particle index

  PairTraversal(const LevelGrids& g, const StencilTable& s, const CellBins& b, const PeriodicBox& bx,
                double sk, const Particles& particles)
      : grids(g), stencils(s), bucket_start(b.bucket_start), slot_particle(b.slot_particle),
        slot_level(b.slot_level), slot_key(b.slot_key), slot_position(b.slot_position),
        slot_radius(b.slot_radius), box(bx), skin(sk), owned(particles.size()), id(particles.id) {}

  //! What the candidate loop needs to know about the particle whose partners it looks for.
  struct Probe {
    Vec3 x;
    double r;
    int i;  //!< particle index
    bool ghost_row;
    bool few_cells;  //!< the level's grid has a side with under 3 cells: minimum image needed
  };

  //! Calls visit.cell() for every stencil cell within reach, visit.candidate() for every candidate and visit.pair(j) (j a particle index) for every
  //! pair of the particle in slot k that this slot owns.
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
      int cell[3];
      double below2[3], above2[3];  // squared distances from x to the lower and upper faces of its cell
      p.few_cells = false;
      for (int d = 0; d < 3; ++d) {
        cell[d] = g.coordinate(p.x[d], d);
        const double below = p.x[d] - (g.origin[d] + cell[d] * g.cell_length[d]);
        const double above = g.cell_length[d] - below;
        below2[d] = below * below;
        above2[d] = above * above;
        p.few_cells = p.few_cells || g.cells[d] < 3;
      }
      const double reach = p.r + g.max_radius + skin;
      const double reach2 = reach * reach;
      // Same level: the half stencil (forward cells; in the home cell, later slots only), or with
      // a side under 3 cells the whole deduplicated box with later slots only. Cross level: all.
      const bool half = L == home && st.half;
      const int min_slot_all = (L == home && !st.half) ? k + 1 : 0;
      for (int dz = half ? 0 : st.lo[2]; dz <= st.hi[2]; ++dz) {
        int cz;
        double sz, gz2;
        neighbour_cell(g, 2, cell[2], dz, below2, above2, cz, sz, gz2);
        if (gz2 >= reach2) continue;  // the whole plane is beyond reach
        for (int dy = (half && dz == 0) ? 0 : st.lo[1]; dy <= st.hi[1]; ++dy) {
          int cy;
          double sy, gy2;
          neighbour_cell(g, 1, cell[1], dy, below2, above2, cy, sy, gy2);
          // The whole row is beyond reach (rounding cannot make a cell of it nearer: sums of
          // non-negative terms are monotone in every term).
          if (gy2 + gz2 >= reach2) continue;
          const bool home_row = half && dz == 0 && dy == 0;
          // A run of cells scanned as one slot range: [run_first, run_last), periodic shift run_sx.
          bool run_open = false;
          int run_first = 0, run_last = 0;
          double run_sx = 0.0;
          for (int dx = home_row ? 0 : st.lo[0]; dx <= st.hi[0]; ++dx) {
            int cx;
            double sx, gx2;
            neighbour_cell(g, 0, cell[0], dx, below2, above2, cx, sx, gx2);
            if ((gx2 + gy2) + gz2 >= reach2) continue;  // the sum of a cell-by-cell walk, bit for bit
            visit.cell();
            const long long key = g.key(cx, cy, cz);
            const long long bucket = g.bucket(key);
            int first = bucket_start(bucket);
            const int last = bucket_start(bucket + 1);
            // Later slots only: in the home cell of a half stencil, or everywhere (min_slot_all).
            const int min_slot = (home_row && dx == 0) ? k + 1 : min_slot_all;
            if (first < min_slot) first = min_slot;
            if (!g.dense) {  // hashed: a bucket may hold other cells too, so one cell at a time
              scan(p, first, last, key, false, Vec3{{sx, sy, sz}}, visit);
              continue;
            }
            // Dense: extend the open run when this cell's slots follow it in the same image. A cell
            // joined this way never needs "later slots only" beyond the run's: the home cell of a
            // half stencil opens its run (and its successors' slots all come after k), and with
            // min_slot_all every cell has the same bound.
            if (run_open && first == run_last && sx == run_sx) {
              if (last > run_last) run_last = last;
              continue;
            }
            if (run_open) scan(p, run_first, run_last, 0, true, Vec3{{run_sx, sy, sz}}, visit);
            run_open = true;
            run_first = first;
            run_last = last < first ? first : last;
            run_sx = sx;
          }
          if (run_open) scan(p, run_first, run_last, 0, true, Vec3{{run_sx, sy, sz}}, visit);
        }
      }
    }
  }

  //! Cell coordinate c, periodic shift s (x_j + shift lies next to x) and squared gap g2 of the
  //! neighbour at offset o along side d of a cell at coordinate home.
  KOKKOS_INLINE_FUNCTION void neighbour_cell(const GridGeometry& g, const int d, const int home, const int o,
                                             const double* below2, const double* above2, int& c, double& s,
                                             double& g2) const {
    c = home + o;
    s = 0.0;
    g2 = 0.0;
    if (g.cells[d] >= 3) {
      if (o != 0) g2 = o < 0 ? below2[d] : above2[d];
      if (c < 0) {
        c += g.cells[d];
        s = -box.length[d];
      } else if (c >= g.cells[d]) {
        c -= g.cells[d];
        s = box.length[d];
      }
    } else if (c >= g.cells[d]) {
      c -= g.cells[d];  // the neighbour lies on both sides: no face to measure from
    }
  }

  //! The candidates in slots [first, last) (of cell `key` only, unless `dense`).
  template <class Visitor>
  KOKKOS_INLINE_FUNCTION void scan(const Probe& p, const int first, const int last, const long long key,
                                   const bool dense, const Vec3& shift, Visitor& visit) const {
    for (int m = first; m < last; ++m) {
      if (!dense && slot_key(m) != key) continue;  // another cell hashed to this bucket
      visit.candidate();
      // x − (x_j + shift) is the minimum image for every pair within reach (cells no smaller
      // than the reach, at least 3 per side), computed with the same operations as
      // PeriodicBox::minimum_image, so both agree to the bit.
      Vec3 dx;
      for (int d = 0; d < 3; ++d) dx[d] = (p.x[d] - slot_position(m, d)) - shift[d];
      if (p.few_cells) dx = box.minimum_image(dx);
      const double cut = p.r + slot_radius(m) + skin;
      if (norm2(dx) >= cut * cut) continue;
      const int j = slot_particle(m);
      if (p.ghost_row || j >= owned) {  // kept only where its carrier is owned
        const int carrier = carries_pair(p.r, id(p.i), slot_radius(m), id(j)) ? p.i : j;
        if (carrier >= owned) continue;
      }
      visit.pair(j);
    }
  }
};

}  // namespace polydem::neighbor
