#pragma once
//! Half Verlet neighbor list in compressed sparse rows: the partners of particle i are
//! neighbors(offsets(i)) .. neighbors(offsets(i+1) − 1), each unordered pair stored once.
//! Per-contact state (tangential history) lives in arrays parallel to `neighbors`, so the force
//! kernel indexes it by slot.
#include "core/types.hpp"

namespace polydem::neighbor {

struct NeighborList {
  Kokkos::View<int*, MemSpace> offsets;    //!< size count + 1
  Kokkos::View<int*, MemSpace> neighbors;  //!< size offsets(count)
  int count = 0;                           //!< rows (particles)
  double cutoff_skin = 0.0;                //!< pairs stored: |x_i − x_j| < r_i + r_j + cutoff_skin
  int pairs() const { return static_cast<int>(neighbors.extent(0)); }
};

}  // namespace polydem::neighbor
