#pragma once
//! Size levels of the hierarchical stencil search (the paper's "particle types" / LAMMPS's
//! "collections").
//!
//! Interaction size of particle i: s_i = 2 r_i + skin, the largest pair cut-off r_i + r_j + skin
//! it can have with a partner no larger than itself. Level L holds the particles with
//! upper_size[L-1] < s_i <= upper_size[L] (the last level takes everything above too). The cell
//! grid of level L has cells no smaller than the largest s_i at that level, so every pair whose
//! larger partner is at level L is at most one cell apart in that grid.
#include <ostream>
#include <string>
#include <vector>

namespace polydem::neighbor {

//! Upper bound on the number of levels (the input allows 16); fixed so that per-level data can
//! be passed to kernels by value in a Kokkos::Array.
constexpr int kMaxLevels = 16;

//! How the levels are chosen.
struct LevelSpec {
  //! Number of log-spaced levels; 0 = automatic (times a few counts at the first build and
  //! keeps the fastest). Ignored when upper_diameters is given.
  int count = 0;
  //! Explicit level boundaries as particle diameters (m), ascending: level L holds diameters up
  //! to upper_diameters[L]; one more level is added above the last boundary when particles are
  //! larger than it.
  std::vector<double> upper_diameters;
  //! Cells per interaction size along a side: 0 = automatic (2, i.e. cells of half the level's
  //! largest interaction size and a stencil two cells deep, on every level with enough particles
  //! per cell; 1 elsewhere); 1 = cells no smaller than the largest interaction size everywhere
  //! (the standard link-cell, used by "bin"); 2 = half-size cells wherever the grid allows.
  int subdivision = 0;
  //! Prune stencil cells by geometry: skip planes, rows and end cells farther from the particle
  //! than r_i + (the level's, or the cell's own, largest radius) + skin. false = the textbook
  //! link-cell: every particle in every stencil cell is a candidate (used by "bin", the baseline
  //! the hierarchical search is measured against; "multi" with count 1 is the pruned one grid).
  bool prune = true;
  //! List the cross-level stencils of the sparse coarse levels per cell (cross_level_lists.hpp)
  //! instead of walking them from every finer particle. false: always walk (for comparisons).
  bool cross_level_lists = true;
};

//! The boundaries in use, in interaction-size units (m).
struct SizeLevels {
  std::vector<double> upper_size;  //!< ascending; the last entry is the largest s_i
  int count() const { return static_cast<int>(upper_size.size()); }
};

//! `count` levels with logarithmically spaced boundaries between s_min and s_max:
//! upper_size[L] = s_min (s_max / s_min)^((L + 1) / count).
SizeLevels log_spaced_levels(double s_min, double s_max, int count);

//! Levels from explicit diameter boundaries (see LevelSpec::upper_diameters).
SizeLevels levels_from_diameters(const std::vector<double>& upper_diameters, double skin, double s_max);

//! What one level holds after a build (for reports and tests).
struct LevelSummary {
  double upper_size = 0.0;     //!< boundary s (m)
  int particles = 0;
  double cell_length[3] = {0.0, 0.0, 0.0};  //!< m
  long long cells[3] = {0, 0, 0};
  bool dense = true;           //!< dense cell array (true) or hashed occupied cells (false)
  int subdivision = 1;         //!< cells per interaction size (the stencil reaches this many cells)
  long long buckets = 0;       //!< entries of the cell (dense) or hash (hashed) table
  //! Entries of the level's per-cell cross-level lists (cross_level_lists.hpp); 0: finer
  //! particles walk its stencil.
  long long listed_entries = 0;
};

//! A table of the levels: boundary, particle count, cell size, grid, storage kind.
void print_levels(std::ostream& out, const std::vector<LevelSummary>& levels);

}  // namespace polydem::neighbor
