#include "neighbor/stencil.hpp"

#include <array>
#include <vector>

namespace polydem::neighbor {

namespace {

//! The distinct offsets along a side with `cells` cells.
std::vector<int> side_offsets(int cells) {
  if (cells >= 3) return {-1, 0, 1};
  if (cells == 2) return {0, 1};
  return {0};
}

bool is_forward(int dx, int dy, int dz) {
  return dz > 0 || (dz == 0 && (dy > 0 || (dy == 0 && dx > 0)));
}

}  // namespace

void make_stencils(const LevelGrids& grids, StencilTable& table) {
  std::vector<std::array<int, 4>> rows;
  Kokkos::Array<int, 2 * kMaxLevels + 1> begin{};
  for (int L = 0; L < grids.count; ++L) {
    const GridGeometry& g = grids.level[L];
    const std::vector<int> ox = side_offsets(g.cells[0]), oy = side_offsets(g.cells[1]),
                           oz = side_offsets(g.cells[2]);
    const bool half = g.cells[0] >= 3 && g.cells[1] >= 3 && g.cells[2] >= 3;
    begin[StencilTable::same_level(L)] = static_cast<int>(rows.size());
    for (int dz : oz)
      for (int dy : oy)
        for (int dx : ox) {
          const bool home = dx == 0 && dy == 0 && dz == 0;
          if (half && !home && !is_forward(dx, dy, dz)) continue;
          rows.push_back({dx, dy, dz, (home || !half) ? 1 : 0});
        }
    begin[StencilTable::cross_level(L)] = static_cast<int>(rows.size());
    for (int dz : oz)
      for (int dy : oy)
        for (int dx : ox) rows.push_back({dx, dy, dz, 0});
  }
  for (int s = 2 * grids.count; s <= 2 * kMaxLevels; ++s) begin[s] = static_cast<int>(rows.size());

  // Unchanged stencils (the usual case between rebuilds) need no new device copy.
  bool same = table.offsets.extent(0) == rows.size();
  for (int s = 0; same && s <= 2 * kMaxLevels; ++s) same = table.begin[s] == begin[s];
  if (same) {
    auto current = Kokkos::create_mirror_view_and_copy(HostSpace(), table.offsets);
    for (std::size_t r = 0; same && r < rows.size(); ++r)
      for (int c = 0; c < 4; ++c) same = same && current(r, c) == rows[r][c];
    if (same) return;
  }
  Kokkos::View<int* [4], MemSpace> offsets("neighbor::stencil", rows.size());
  auto host = Kokkos::create_mirror_view(offsets);
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (int c = 0; c < 4; ++c) host(r, c) = rows[r][c];
  Kokkos::deep_copy(offsets, host);
  table.offsets = offsets;
  table.begin = begin;
}

}  // namespace polydem::neighbor
