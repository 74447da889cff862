#pragma once
//! Cross-level stencils expanded once per coarse particle: for a coarse level L, every cell of
//! L's grid gets the list of L's particles (slot and periodic image) that a finer particle in
//! that cell could touch. A finer particle then reads one list per coarser level instead of
//! walking L's full stencil (up to 9 rows of 3 cells, or 25 rows of 5 with sub-cells), which is
//! most of the row work of a wide PSD: the fine particles are the many, and the coarse levels
//! are sparse.
//!
//! The one-way search is unchanged: the finer particle is located in L's grid and its partners
//! at L are the particles of the stencil cells around it; here that stencil is applied from the
//! coarse side in advance. Coarse particle m (radius r_m, in cell c of L) is listed in cell
//! c − o for every stencil offset o whose cell box lies within r_m + R_fine + skin of it (R_fine:
//! the largest radius of the levels below L), which is every cell holding a finer particle
//! within pair reach r_i + r_m + skin of m. The periodic image is the stencil's (stencil_neighbour
//! of the listed cell at offset o), so a candidate's separation is computed with the same
//! operations, and to the same bits, as in the stencil walk.
//!
//! Listing pays where the coarse level is small against the finer ones: a level is listed when
//! its particles times its stencil's cells are at most kListedCellsPerFinerParticle per particle
//! below it (memory O(N)), its grid is dense, and some finer level has particles. Entries are
//! sorted by slot within a cell, so the lists, like the bins, do not depend on the order of the
//! atomic fill.
#include <cstddef>

#include "core/box.hpp"
#include "neighbor/cell_grid.hpp"
#include "neighbor/stencil.hpp"

namespace polydem::neighbor {

//! A level is listed while its particles times its stencil's cells are at most this many per
//! particle of the levels below it: the lists then take at most 5 bytes x this per finer
//! particle, and replace up to a stencil's rows (9 or 25) per finer particle.
constexpr long long kListedCellsPerFinerParticle = 4;

struct CrossLevelLists {
  Kokkos::Array<int, kMaxLevels> listed{};      //!< 1: level L's cross-level stencil is listed
  Kokkos::View<int*, MemSpace> start;           //!< total_buckets + 1: entries of bucket b
  Kokkos::View<int*, MemSpace> slot;            //!< per entry: the coarse particle's slot
  Kokkos::View<unsigned char*, MemSpace> image; //!< per entry: periodic image (image_code)
  Kokkos::View<int*, MemSpace> level_ends;     //!< scratch: entries before each level's buckets
  Kokkos::View<int*, MemSpace>::HostMirror level_ends_host;
  long long level_entries[kMaxLevels] = {};  //!< entries per level (host)

  std::size_t memory_bytes() const;
};

//! Periodic image s_d in {-1, 0, +1} per side as one code 0 .. 26.
KOKKOS_INLINE_FUNCTION int image_code(const int s[3]) { return (s[0] + 1) + 3 * (s[1] + 1) + 9 * (s[2] + 1); }
//! The shift along d of image `code`: -L, 0 or +L (the same doubles stencil_neighbour gives).
KOKKOS_INLINE_FUNCTION double image_shift(const int code, const int d, const PeriodicBox& box) {
  const int s = (d == 0 ? code : (d == 1 ? code / 3 : code / 9)) % 3 - 1;
  return s < 0 ? -box.length[d] : (s > 0 ? box.length[d] : 0.0);
}

//! Chooses the listed levels (see the header comment; none unless `enabled`) and builds their
//! lists for the particles binned in `bins`.
void build_cross_level_lists(const LevelGrids& grids, const StencilTable& stencils, const CellBins& bins,
                             const PeriodicBox& box, double skin, bool enabled, CrossLevelLists& lists);

}  // namespace polydem::neighbor
