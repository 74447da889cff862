#pragma once
//! Cell stencils, precomputed per level pair and stored per target grid (a stencil depends only
//! on whether the search stays in one level, and on the target grid's cell counts).
//!
//!  - same level (stencil same_level(L)): the half stencil, the home cell plus the 13 neighbours
//!    that are lexicographically "forward" in (z, y, x); in the home cell a partner must come
//!    later in slot order. Each same-level pair is then found once.
//!  - cross level (stencil cross_level(L)): the particle of a smaller level S < L is located in
//!    L's grid and examines all 27 cells around it; the search never runs from large to small,
//!    so each cross-level pair is found once (the one-way search of the paper).
//!
//! A grid with fewer than 3 cells along some side would make offsets −1 and +1 the same cell.
//! There the offsets are deduplicated ({0, +1} for 2 cells, {0} for 1), and the same-level
//! stencil becomes the full deduplicated one with "partner later in slot order" on every cell.
#include "neighbor/cell_grid.hpp"

namespace polydem::neighbor {

struct StencilTable {
  //! Rows (dx, dy, dz, ordered): ordered = 1 means only partners in later slots are taken.
  Kokkos::View<int* [4], MemSpace> offsets;
  //! Stencil s covers rows begin[s] .. begin[s + 1] − 1.
  Kokkos::Array<int, 2 * kMaxLevels + 1> begin{};

  KOKKOS_INLINE_FUNCTION static int same_level(int L) { return 2 * L; }
  KOKKOS_INLINE_FUNCTION static int cross_level(int L) { return 2 * L + 1; }
};

//! Builds the stencils of every level of `grids` (reusing `table`'s storage when unchanged).
void make_stencils(const LevelGrids& grids, StencilTable& table);

}  // namespace polydem::neighbor
