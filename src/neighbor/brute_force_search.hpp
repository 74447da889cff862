#pragma once
//! The O(N^2) reference search ("brute"): every pair i < j is tested, one device thread per row.
#include "neighbor/neighbor_search.hpp"

namespace polydem::neighbor {

class BruteForceSearch final : public NeighborSearch {
 public:
  std::string method() const override { return "brute"; }
  //! The identity: brute force gains nothing from locality.
  Kokkos::View<int*, MemSpace> locality_order(const Particles& particles, const PeriodicBox& box,
                                              double skin) override;
  void build(const Particles& particles, const PeriodicBox& box, double skin, NeighborList& list) override;
  const NeighborStats& stats() const override { return stats_; }
  void print_levels(std::ostream& out) const override;

 private:
  NeighborStats stats_;
};

}  // namespace polydem::neighbor
