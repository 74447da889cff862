#include "neighbor/stencil.hpp"

namespace polydem::neighbor {

void make_stencils(const LevelGrids& grids, StencilTable& table) {
  table = StencilTable{};
  for (int L = 0; L < grids.count; ++L) {
    const GridGeometry& g = grids.level[L];
    LevelStencil& s = table.level[L];
    s.half = 1;
    for (int d = 0; d < 3; ++d) {
      // The distinct offsets along a side with g.cells[d] cells.
      s.lo[d] = g.cells[d] >= 3 ? -1 : 0;
      s.hi[d] = g.cells[d] >= 2 ? 1 : 0;
      if (g.cells[d] < 3) s.half = 0;
    }
  }
}

}  // namespace polydem::neighbor
