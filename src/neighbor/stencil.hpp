#pragma once
//! Cell stencils, precomputed per level pair and stored per target grid (a stencil depends only
//! on whether the search stays in one level, and on the target grid's cell counts).
//!
//!  - same level: the half stencil, the home cell plus the cells of the (2 sub + 1)^3 box that
//!    are lexicographically "forward" in (z, y, x) (13 with sub = 1, 62 with sub = 2); in the
//!    home cell a partner must come later in slot order. Each same-level pair is then found once.
//!  - cross level: the particle of a smaller level S < L is located in L's grid and examines the
//!    whole box around it; the search never runs from large to small, so each cross-level pair is
//!    found once (the one-way search of the paper).
//! Offsets reach sub cells each way (sub: the grid's subdivision, cells no smaller than the
//! level's largest interaction size over sub), so every partner is inside the box.
//!
//! A grid with fewer than 2 sub + 1 cells along some side would make offsets -sub and +sub the
//! same cell; binning gives such grids sub = 1. With sub = 1 and under 3 cells, the offsets are
//! deduplicated ({0, +1} for 2 cells, {0} for 1), and the same-level stencil becomes the full
//! deduplicated one with "partner later in slot order" on every cell.
//!
//! Both stencils of a level are boxes of offsets lo[d] .. hi[d] per side (the half stencil is the
//! forward part of its box), so a level's stencil is six small integers and a flag, passed to the
//! kernels by value; the traversal walks them as z planes and y rows, and each row as one x range
//! (pair_traversal.hpp).
#include "neighbor/cell_grid.hpp"

namespace polydem::neighbor {

//! The offsets of one level's stencils: lo[d] .. hi[d] along side d (-sub .. sub with at least
//! 2 sub + 1 cells; with sub = 1: 0 .. 1 with 2 cells, 0 .. 0 with 1).
struct LevelStencil {
  int lo[3] = {0, 0, 0};
  int hi[3] = {0, 0, 0};
  //! 1 along a side with 2 sub + 1 cells or more (periodic shifts, gaps to the faces prune);
  //! 0 along a side with deduplicated offsets (no shift: the scan takes the minimum image).
  int full[3] = {1, 1, 1};
  //! 1: every side is full and the same-level stencil is the half (forward) one;
  //! 0: the same-level stencil is the whole box, each cell with "partner later in slot order".
  int half = 1;
};

struct StencilTable {
  Kokkos::Array<LevelStencil, kMaxLevels> level;
};

//! Builds the stencils of every level of `grids`.
void make_stencils(const LevelGrids& grids, StencilTable& table);

//! Cell coordinate c and periodic shift s (x_j + s lies next to the home cell) of the neighbour at
//! offset o along side d of a cell at coordinate home (no shift along a deduplicated side).
KOKKOS_INLINE_FUNCTION void stencil_neighbour(const GridGeometry& g, const LevelStencil& st, const PeriodicBox& box,
                                              const int d, const int home, const int o, int& c, double& s) {
  c = home + o;
  s = 0.0;
  if (c < 0) {
    c += g.cells[d];
    s = -box.length[d];
  } else if (c >= g.cells[d]) {
    c -= g.cells[d];
    if (st.full[d]) s = box.length[d];  // else the neighbour lies on both sides: no shift
  }
}

//! Squared gaps gap2[d][o + sub] from x (in cell `cell` of g) to the cell at offset o along d: 0
//! for o = 0; along a side of 2 cells the other cell is next to x on both sides, along one of 1
//! cell it is x's own. Every gap is a lower bound of the distance (minimum image) to any point
//! of that cell. Returns whether some side is deduplicated (the minimum image is then needed).
KOKKOS_INLINE_FUNCTION bool stencil_gaps(const GridGeometry& g, const LevelStencil& st, const Vec3& x,
                                         const int cell[3], double gap2[3][2 * kMaxSubdivision + 1]) {
  const int sub = g.sub;
  bool few_cells = false;
  for (int d = 0; d < 3; ++d) {
    const double below = x[d] - (g.origin[d] + cell[d] * g.cell_length[d]);
    const double above = g.cell_length[d] - below;
    gap2[d][sub] = 0.0;
    for (int o = 1; o <= sub; ++o) {
      const double b = below + (o - 1) * g.cell_length[d], a = above + (o - 1) * g.cell_length[d];
      const double both = b < a ? b : a;
      gap2[d][sub - o] = st.full[d] ? b * b : 0.0;
      gap2[d][sub + o] = st.full[d] ? a * a : (g.cells[d] == 2 ? both * both : 0.0);
    }
    few_cells = few_cells || !st.full[d];
  }
  return few_cells;
}

}  // namespace polydem::neighbor
