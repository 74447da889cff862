#include "comm/decomposition.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace polydem::comm {

std::array<int, 3> automatic_grid(int ranks, const PeriodicBox& box) {
  std::array<int, 3> best{{ranks, 1, 1}};
  double best_area = std::numeric_limits<double>::max();
  // Largest px first, then py: among equal surfaces, z (the axial direction of a triaxial test,
  // which shortens) is split last.
  for (int px = ranks; px >= 1; --px) {
    if (ranks % px) continue;
    for (int py = ranks / px; py >= 1; --py) {
      if ((ranks / px) % py) continue;
      const int pz = ranks / px / py;
      const double lx = box.length[0] / px, ly = box.length[1] / py, lz = box.length[2] / pz;
      const double area = lx * ly + ly * lz + lz * lx;
      if (area < best_area * (1.0 - 1e-12)) {
        best_area = area;
        best = {{px, py, pz}};
      }
    }
  }
  return best;
}

Decomposition::Decomposition(MPI_Comm comm, const std::array<int, 3>& requested, const PeriodicBox& box)
    : comm_(comm) {
  MPI_Comm_rank(comm, &rank_);
  MPI_Comm_size(comm, &ranks_);
  const bool automatic = requested[0] == 0 && requested[1] == 0 && requested[2] == 0;
  if (automatic) {
    grid_ = automatic_grid(ranks_, box);
  } else {
    if (requested[0] < 1 || requested[1] < 1 || requested[2] < 1 ||
        static_cast<long long>(requested[0]) * requested[1] * requested[2] != ranks_) {
      std::ostringstream why;
      why << "[domain] grid = [" << requested[0] << ", " << requested[1] << ", " << requested[2]
          << "] needs " << static_cast<long long>(requested[0]) * requested[1] * requested[2]
          << " ranks but the run has " << ranks_ << " (each entry >= 1 and their product the rank count; "
          << "[0, 0, 0] chooses automatically)";
      throw std::invalid_argument(why.str());
    }
    grid_ = requested;
  }
  coords_ = {{rank_ % grid_[0], (rank_ / grid_[0]) % grid_[1], rank_ / (grid_[0] * grid_[1])}};
  for (int d = 0; d < 3; ++d) {
    std::array<int, 3> down = coords_, up = coords_;
    down[d] = (coords_[d] + grid_[d] - 1) % grid_[d];
    up[d] = (coords_[d] + 1) % grid_[d];
    lower_[d] = (down[2] * grid_[1] + down[1]) * grid_[0] + down[0];
    upper_[d] = (up[2] * grid_[1] + up[1]) * grid_[0] + up[0];
  }
}

int Decomposition::owner_of_fraction(const std::array<double, 3>& s) const {
  int c[3];
  for (int d = 0; d < 3; ++d) {
    c[d] = static_cast<int>(std::floor(s[d] * grid_[d]));
    c[d] = c[d] < 0 ? 0 : (c[d] >= grid_[d] ? grid_[d] - 1 : c[d]);
  }
  return (c[2] * grid_[1] + c[1]) * grid_[0] + c[0];
}

int Decomposition::owner_of(const PeriodicBox& box, const Vec3& x) const {
  const Vec3 w = box.wrap(x);
  std::array<double, 3> s;
  for (int d = 0; d < 3; ++d) s[d] = (w[d] - box.lo[d]) / box.length[d];
  return owner_of_fraction(s);
}

void Decomposition::require_fits(const PeriodicBox& box, double halo) const {
  static const char* axis = "xyz";
  for (int d = 0; d < 3; ++d) {
    if (grid_[d] == 1) continue;
    const double width = box.length[d] / grid_[d];
    if (width < halo) {
      std::ostringstream why;
      why << "[domain] " << describe() << ": subdomains are " << width << " m thick along " << axis[d]
          << ", thinner than the largest ghost halo " << halo << " m (2 r_max + skin); use fewer ranks along "
          << axis[d] << " (at most " << static_cast<int>(std::floor(box.length[d] / halo)) << ") or a larger sample";
      throw std::invalid_argument(why.str());
    }
  }
}

std::string Decomposition::describe() const {
  std::ostringstream out;
  out << grid_[0] << " x " << grid_[1] << " x " << grid_[2] << " subdomains";
  return out.str();
}

}  // namespace polydem::comm
