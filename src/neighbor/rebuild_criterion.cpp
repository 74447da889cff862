#include "neighbor/rebuild_criterion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "neighbor/neighbor_search.hpp"

namespace polydem::neighbor {

namespace {
//! Absolute slack of the bound, added once per step and to every measurement: what rounding
//! can add in one step to the displacement of a coordinate (the drift's and the remap's
//! additions, a few ulps of the largest coordinate) or to a measured displacement (a difference
//! of such coordinates). 16 ulps, to be safe; ~1e-17 m for a box of a few mm.
double round_off_margin(const PeriodicBox& box) {
  double coordinate = 0.0, length = 0.0;
  for (int d = 0; d < 3; ++d) {
    coordinate = std::max({coordinate, std::fabs(box.lo[d]), std::fabs(box.lo[d] + box.length[d])});
    length = std::max(length, box.length[d]);
  }
  return 16.0 * std::numeric_limits<double>::epsilon() * (coordinate + length);
}
}  // namespace

void RebuildCriterion::record_build(const Particles& particles, const PeriodicBox& box, double skin) {
  const int n = particles.size();
  if (reference_position_.extent(0) != static_cast<std::size_t>(n))
    reference_position_ = VectorView(Kokkos::ViewAllocateWithoutInitializing("neighbor::reference_position"), n);
  // Owned particles only (ghosts follow their owners' moves through the exchange).
  Kokkos::deep_copy(reference_position_, Kokkos::subview(particles.position, std::make_pair(0, n), Kokkos::ALL()));
  reference_box_ = box;
  skin_ = skin;
  max_cutoff_ = largest_cutoff(particles, skin);
  builds_ += 1;
  displacement_bound_ = round_off_margin(box);
  bound_box_ = box;
}

void RebuildCriterion::restore(const RebuildReference& saved) {
  reference_position_ = VectorView(Kokkos::ViewAllocateWithoutInitializing("neighbor::reference_position"),
                                   saved.position.extent(0));
  Kokkos::deep_copy(reference_position_, saved.position);
  reference_box_ = saved.box;
  skin_ = saved.skin;
  max_cutoff_ = saved.max_cutoff;
  builds_ = saved.builds;
  displacement_bound_ = std::numeric_limits<double>::infinity();  // measured at the next check
}

RebuildCheck RebuildCriterion::check(const Particles& particles, const PeriodicBox& box, double drift) {
  RebuildCheck result;
  const int n = particles.size();
  if (builds_ == 0 || reference_position_.extent(0) != static_cast<std::size_t>(n)) return result;

  double stretch = 1.0;
  for (int d = 0; d < 3; ++d) stretch = std::min(stretch, box.length[d] / reference_box_.length[d]);
  result.strain_closure = (1.0 - stretch) * max_cutoff_;

  // The bound after this step: u ← s ⊙ (u + drift), with margins for the round-off of the
  // step's coordinates and of the bound's own arithmetic.
  double growth = 1.0;
  for (int d = 0; d < 3; ++d) growth = std::max(growth, box.length[d] / bound_box_.length[d]);
  displacement_bound_ = growth * (displacement_bound_ + drift) * (1.0 + 1e-12) + round_off_margin(box);
  bound_box_ = box;
  if (2.0 * displacement_bound_ + result.strain_closure <= skin_) {  // false for an infinite bound
    result.max_displacement = displacement_bound_;
    result.measured = false;
    result.rebuild = false;
    return result;
  }
  measurements_ += 1;

  const VectorView x = particles.position, x0 = reference_position_;
  // Per step: the affine map's factors once (not three divisions per particle), and the
  // minimum image by the inverse lengths (the same image for every displacement below L/2).
  Vec3 centre_now, centre_then, scale;
  for (int d = 0; d < 3; ++d) {
    centre_now[d] = box.centre(d);
    centre_then[d] = reference_box_.centre(d);
    scale[d] = box.length[d] / reference_box_.length[d];
  }
  const MinimumImage image(box);
  double max_u2 = 0.0;
  Kokkos::parallel_reduce(
      "neighbor::max_displacement", Kokkos::RangePolicy<ExecSpace>(0, n),
      KOKKOS_LAMBDA(const int i, double& m) {
        Vec3 affine;
        for (int d = 0; d < 3; ++d) affine[d] = centre_now[d] + (x0(i, d) - centre_then[d]) * scale[d];
        const double u2 = norm2(image(load3(x, i) - affine));
        m = u2 > m ? u2 : m;
      },
      Kokkos::Max<double>(max_u2));
  result.max_displacement = std::sqrt(max_u2);
  result.rebuild = 2.0 * result.max_displacement + result.strain_closure > skin_;
  displacement_bound_ = result.max_displacement + round_off_margin(box);
  return result;
}

}  // namespace polydem::neighbor
