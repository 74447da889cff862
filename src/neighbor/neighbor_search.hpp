#pragma once
//! One interface for the three neighbor searches, so the run loop and the tests can swap them:
//!  - "multi": the hierarchical stencil method (size levels, one grid per level, half stencils
//!    within a level, one-way search from small to large across levels);
//!  - "bin": the standard link-cell method, one grid with cells sized by the largest particle
//!    and every particle of the half stencil's 14 cells a candidate (the same code as "multi"
//!    with a single level, full-size cells and no pruning of stencil cells);
//!  - "brute": every pair tested, O(N^2), device-parallel; the reference of the tests.
//!
//! A rebuild, as the run loop does it:
//!   order = search.locality_order(particles, box, skin);   // new index -> old index
//!   permute(particles, order);  (and remap the contact history with `order`)
//!   search.build(particles, box, skin, list);
//! build() accepts particles in any order; sorted ones make it (and the force loop) faster.
#include <memory>
#include <ostream>
#include <string>

#include "core/box.hpp"
#include "core/particles.hpp"
#include "neighbor/neighbor_list.hpp"
#include "neighbor/size_levels.hpp"

namespace polydem::neighbor {

//! What the last build did.
struct NeighborStats {
  long long candidates = 0;      //!< pairs whose distance was computed
  long long pairs = 0;           //!< pairs stored in the list
  std::size_t memory_bytes = 0;  //!< device memory held by the search and the list
  long long builds = 0;          //!< builds since construction
  int levels = 1;                //!< size levels used
  double build_seconds = 0.0;    //!< wall time of the last build (fenced)
  long long cells = 0;           //!< stencil cells scanned (multi and bin; 0 for brute)
  long long rows = 0;            //!< stencil rows scanned (multi and bin; 0 for brute)
};

class NeighborSearch {
 public:
  virtual ~NeighborSearch() = default;
  virtual std::string method() const = 0;

  //! Permutation for locality (new index -> old index): by level, then cell. The caller applies
  //! it with polydem::permute and to the contact history.
  virtual Kokkos::View<int*, MemSpace> locality_order(const Particles& particles, const PeriodicBox& box,
                                                      double skin) = 0;

  //! Builds the half list of all pairs with |minimum_image(x_i − x_j)| < r_i + r_j + skin
  //! (skin in metres). Throws std::runtime_error when a box side is under twice the largest
  //! cut-off 2 r_max + skin (the minimum image would be ambiguous).
  virtual void build(const Particles& particles, const PeriodicBox& box, double skin, NeighborList& list) = 0;

  virtual const NeighborStats& stats() const = 0;

  //! Frees what only a build uses (cell bins, the row cache) until the next build, which
  //! allocates it again: a run holds ~100 bytes a particle less between builds. Benchmarks that
  //! time builds back to back keep it.
  virtual void release_scratch() {}

  //! Levels chosen, their particle counts and cell sizes (after a build).
  virtual void print_levels(std::ostream& out) const = 0;
};

//! method: "multi", "bin" or "brute". `levels` is used by "multi" only.
std::unique_ptr<NeighborSearch> make_neighbor_search(const std::string& method, const LevelSpec& levels = {});
//! The same with a level count (0 = automatic), as in the input deck.
std::unique_ptr<NeighborSearch> make_neighbor_search(const std::string& method, int levels);

//! Largest cut-off 2 r_max + skin of the particles (one device reduction).
double largest_cutoff(const Particles& particles, double skin);

//! Throws std::runtime_error unless every box side is at least 2 × max_cutoff.
void require_box_fits(const PeriodicBox& box, double max_cutoff);

//! `counts` has one entry per row plus one; on return it holds the CSR offsets (exclusive scan)
//! and the total is returned.
int counts_to_offsets(const Kokkos::View<int*, MemSpace>& counts);

}  // namespace polydem::neighbor
