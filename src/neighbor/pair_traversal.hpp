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

  //! Calls visit.candidate() for every candidate and visit.pair(j) (j a particle index) for every
  //! pair of the particle in slot k that this slot owns.
  template <class Visitor>
  KOKKOS_INLINE_FUNCTION void for_each_partner(const int k, Visitor& visit) const {
    const Vec3 x = load3(slot_position, k);
    const double r = slot_radius(k);
    const int home = slot_level(k);
    const int i = slot_particle(k);
    const bool ghost_row = i >= owned;
    const int last_level = ghost_row ? home + 1 : grids.count;
    for (int L = home; L < last_level; ++L) {
      const GridGeometry& g = grids.level[L];
      if (g.particles == 0) continue;
      int cell[3];
      double below[3], above[3];  // distances from x to the lower and upper faces of its cell
      bool few_cells = false;     // a side with under 3 cells: separations by minimum image there
      for (int d = 0; d < 3; ++d) {
        cell[d] = g.coordinate(x[d], d);
        below[d] = x[d] - (g.origin[d] + cell[d] * g.cell_length[d]);
        above[d] = g.cell_length[d] - below[d];
        few_cells = few_cells || g.cells[d] < 3;
      }
      const double reach = r + g.max_radius + skin;
      const double reach2 = reach * reach;
      const int s = L == home ? StencilTable::same_level(L) : StencilTable::cross_level(L);
      for (int row = stencils.begin[s]; row < stencils.begin[s + 1]; ++row) {
        int c[3];
        Vec3 shift;  // periodic image of the neighbour cell: x_j + shift lies next to x
        double gap2 = 0.0;
        for (int d = 0; d < 3; ++d) {
          const int o = stencils.offsets(row, d);
          c[d] = cell[d] + o;
          shift[d] = 0.0;
          if (g.cells[d] >= 3) {
            if (o != 0) {
              const double gap = o < 0 ? below[d] : above[d];
              gap2 += gap * gap;
            }
            if (c[d] < 0) {
              c[d] += g.cells[d];
              shift[d] = -box.length[d];
            } else if (c[d] >= g.cells[d]) {
              c[d] -= g.cells[d];
              shift[d] = box.length[d];
            }
          } else if (c[d] >= g.cells[d]) {
            c[d] -= g.cells[d];  // the neighbour lies on both sides: no face to measure from
          }
        }
        if (gap2 >= reach2) continue;
        const bool ordered = stencils.offsets(row, 3) != 0;
        const long long key = g.key(c[0], c[1], c[2]);
        const long long bucket = g.bucket(key);
        const int last = bucket_start(bucket + 1);
        for (int m = bucket_start(bucket); m < last; ++m) {
          if (!g.dense && slot_key(m) != key) continue;  // another cell hashed to this bucket
          if (ordered && m <= k) continue;
          visit.candidate();
          // x − (x_j + shift) is the minimum image for every pair within reach (cells no smaller
          // than the reach, at least 3 per side), computed with the same operations as
          // PeriodicBox::minimum_image, so both agree to the bit.
          Vec3 dx;
          for (int d = 0; d < 3; ++d) dx[d] = (x[d] - slot_position(m, d)) - shift[d];
          if (few_cells) dx = box.minimum_image(dx);
          const double cut = r + slot_radius(m) + skin;
          if (norm2(dx) >= cut * cut) continue;
          const int j = slot_particle(m);
          if (ghost_row || j >= owned) {  // kept only where its carrier is owned
            const int carrier = carries_pair(r, id(i), slot_radius(m), id(j)) ? i : j;
            if (carrier >= owned) continue;
          }
          visit.pair(j);
        }
      }
    }
  }
};

}  // namespace polydem::neighbor
