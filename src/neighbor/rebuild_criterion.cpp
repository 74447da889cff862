#include "neighbor/rebuild_criterion.hpp"

#include <algorithm>
#include <cmath>

#include "neighbor/neighbor_search.hpp"

namespace polydem::neighbor {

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
}

void RebuildCriterion::restore(const RebuildReference& saved) {
  reference_position_ = VectorView(Kokkos::ViewAllocateWithoutInitializing("neighbor::reference_position"),
                                   saved.position.extent(0));
  Kokkos::deep_copy(reference_position_, saved.position);
  reference_box_ = saved.box;
  skin_ = saved.skin;
  max_cutoff_ = saved.max_cutoff;
  builds_ = saved.builds;
}

RebuildCheck RebuildCriterion::check(const Particles& particles, const PeriodicBox& box) const {
  RebuildCheck result;
  const int n = particles.size();
  if (builds_ == 0 || reference_position_.extent(0) != static_cast<std::size_t>(n)) return result;

  double stretch = 1.0;
  for (int d = 0; d < 3; ++d) stretch = std::min(stretch, box.length[d] / reference_box_.length[d]);
  result.strain_closure = (1.0 - stretch) * max_cutoff_;

  const VectorView x = particles.position, x0 = reference_position_;
  const PeriodicBox now = box, then = reference_box_;
  double max_u2 = 0.0;
  Kokkos::parallel_reduce(
      "neighbor::max_displacement", Kokkos::RangePolicy<ExecSpace>(0, n),
      KOKKOS_LAMBDA(const int i, double& m) {
        Vec3 affine;
        for (int d = 0; d < 3; ++d)
          affine[d] = now.centre(d) + (x0(i, d) - then.centre(d)) * (now.length[d] / then.length[d]);
        m = math::fmax(m, norm2(now.minimum_image(load3(x, i) - affine)));
      },
      Kokkos::Max<double>(max_u2));
  result.max_displacement = std::sqrt(max_u2);
  result.rebuild = 2.0 * result.max_displacement + result.strain_closure > skin_;
  return result;
}

}  // namespace polydem::neighbor
