#pragma once
//! The hierarchical stencil search ("multi"), and with one level the standard link-cell ("bin").
//! See size_levels.hpp (levels), cell_grid.hpp (grids, binning, bounded memory), stencil.hpp
//! (stencils per level pair), cross_level_lists.hpp (coarse stencils listed per cell) and
//! pair_traversal.hpp (the candidate loop).
#include <vector>

#include "neighbor/cell_grid.hpp"
#include "neighbor/cross_level_lists.hpp"
#include "neighbor/neighbor_search.hpp"
#include "neighbor/stencil.hpp"

namespace polydem::neighbor {

class MultiLevelSearch final : public NeighborSearch {
 public:
  //! `method` is the name reported ("multi" or "bin").
  MultiLevelSearch(LevelSpec spec, std::string method);

  std::string method() const override { return method_; }
  Kokkos::View<int*, MemSpace> locality_order(const Particles& particles, const PeriodicBox& box,
                                              double skin) override;
  void build(const Particles& particles, const PeriodicBox& box, double skin, NeighborList& list) override;
  const NeighborStats& stats() const override { return stats_; }
  void print_levels(std::ostream& out) const override;
  void release_scratch() override;

  //! Rows of the level table of the last build.
  std::vector<LevelSummary> level_summaries() const;
  //! Level of every particle (by particle index) at the last build or locality_order.
  Kokkos::View<int*, MemSpace> particle_levels() const { return bins_.particle_level; }

  //! Most level counts the automatic choice tries.
  static constexpr int kAutoMaxLevels = 6;
  //! Cost of one stencil row in candidate-equivalents, for the automatic choice.
  static constexpr double kAutomaticRowCost = 25.0;
  //! Model cost of each candidate count 1, 2, ... once the automatic choice has run (0 for
  //! counts it did not need to try).
  const std::vector<double>& automatic_costs() const { return auto_costs_; }

  //! Builds with the given levels. Public only because nvcc refuses extended device lambdas in
  //! private member functions.
  void build_with(const SizeLevels& levels, const Particles& particles, const PeriodicBox& box, double skin,
                  NeighborList& list);

 private:
  SizeLevels levels_for(const Particles& particles, double skin, int count) const;
  void choose_level_count(const Particles& particles, const PeriodicBox& box, double skin, NeighborList& list);

  LevelSpec spec_;
  std::string method_;
  int auto_count_ = 0;               //!< level count chosen automatically (0: not yet)
  std::vector<double> auto_costs_;   //!< model cost of each candidate count 1, 2, ...
  SizeLevels levels_;
  LevelGrids grids_;
  CellBins bins_;
  StencilTable stencils_;
  CrossLevelLists cross_lists_;
  //! First partners of every row (by slot) found by the count pass, copied by the fill pass;
  //! rows longer than the capacity are walked again. Kept between builds.
  Kokkos::View<int**, MemSpace> row_cache_;
  static constexpr int kMinCacheCapacity = 4, kMaxCacheCapacity = 16;
  int cache_capacity_ = 8;  //!< for the next build: set from the mean row length of the last
  NeighborStats stats_;
};

}  // namespace polydem::neighbor
