#include "neighbor/stencil.hpp"

namespace polydem::neighbor {

void make_stencils(const LevelGrids& grids, StencilTable& table) {
  table = StencilTable{};
  for (int L = 0; L < grids.count; ++L) {
    const GridGeometry& g = grids.level[L];
    LevelStencil& s = table.level[L];
    s.half = 1;
    for (int d = 0; d < 3; ++d) {
      // The distinct offsets along a side with g.cells[d] cells (binning gives sub = 1 unless
      // there are at least 2 sub + 1).
      s.full[d] = g.cells[d] >= 2 * g.sub + 1 ? 1 : 0;
      s.lo[d] = s.full[d] ? -g.sub : 0;
      s.hi[d] = s.full[d] ? g.sub : g.cells[d] - 1;
      if (!s.full[d]) s.half = 0;
    }
  }
}

}  // namespace polydem::neighbor
