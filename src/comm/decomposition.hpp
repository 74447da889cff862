#pragma once
//! Brick decomposition of the periodic box into px × py × pz subdomains, one per MPI rank.
//!
//! Subdomains are fixed in fractional (box-relative) coordinates: rank (cx, cy, cz) owns
//! s_d ∈ [c_d / p_d, (c_d + 1) / p_d) with s = (x − lo) / L, so their bounds follow the box strain
//! with no bookkeeping. Rank numbering: rank = (cz · py + cy) · px + cx.
#include <mpi.h>

#include <array>
#include <string>

#include "core/box.hpp"

namespace polydem::comm {

class Decomposition {
 public:
  //! `requested`: {px, py, pz}, or zeros for the automatic choice (the factorisation of the rank
  //! count with the least subdomain surface for this box). Throws std::invalid_argument naming
  //! the request when its product is not the rank count. Collective only in that every rank
  //! computes the same answer: no message is exchanged.
  Decomposition(MPI_Comm comm, const std::array<int, 3>& requested, const PeriodicBox& box);

  MPI_Comm comm() const { return comm_; }
  int rank() const { return rank_; }
  int ranks() const { return ranks_; }
  const std::array<int, 3>& grid() const { return grid_; }
  const std::array<int, 3>& coords() const { return coords_; }
  int lower_neighbor(int d) const { return lower_[d]; }
  int upper_neighbor(int d) const { return upper_[d]; }
  double lower_fraction(int d) const { return static_cast<double>(coords_[d]) / grid_[d]; }
  double upper_fraction(int d) const { return static_cast<double>(coords_[d] + 1) / grid_[d]; }

  //! Rank owning the point of fractional coordinates s (each in [0, 1)).
  int owner_of_fraction(const std::array<double, 3>& s) const;
  //! Rank owning position x (wrapped into the box first).
  int owner_of(const PeriodicBox& box, const Vec3& x) const;

  //! Throws std::invalid_argument when a divided side's subdomains are thinner than `halo`: ghosts
  //! then would have to come from beyond the next rank, which the exchange does not do. Same
  //! answer on every rank (the box is global), so no rank waits for another.
  void require_fits(const PeriodicBox& box, double halo) const;

  std::string describe() const;  //!< "2 x 1 x 1 subdomains"

 private:
  MPI_Comm comm_;
  int rank_ = 0, ranks_ = 1;
  std::array<int, 3> grid_{{1, 1, 1}}, coords_{{0, 0, 0}}, lower_{{0, 0, 0}}, upper_{{0, 0, 0}};
};

//! The factorisation px · py · pz = ranks with the least total subdomain surface for the box
//! (ties: x split before y, y before z).
std::array<int, 3> automatic_grid(int ranks, const PeriodicBox& box);

}  // namespace polydem::comm
