#include "core/box.hpp"

#include <cmath>

namespace polydem {

PeriodicBox deformed(const PeriodicBox& box, double dt) {
  PeriodicBox next = box;
  for (int d = 0; d < 3; ++d) {
    next.length[d] = box.length[d] * std::exp(box.strain_rate[d] * dt);
    next.lo[d] = box.centre(d) - 0.5 * next.length[d];
  }
  return next;
}

AffineRemap::AffineRemap(const PeriodicBox& before, const PeriodicBox& after) {
  // About the centre: exact for a box that did not change, and the rounding error scales with the
  // strain increment rather than with |x|.
  for (int d = 0; d < 3; ++d) {
    stretch_minus_one[d] = after.length[d] / before.length[d] - 1.0;
    old_centre[d] = before.centre(d);
    centre_shift[d] = after.centre(d) - before.centre(d);
    changed = changed || stretch_minus_one[d] != 0.0 || centre_shift[d] != 0.0;
  }
}

void remap_positions_affine(const PeriodicBox& before, const PeriodicBox& after, VectorView position,
                            int count) {
  const AffineRemap remap(before, after);
  if (!remap.changed) return;
  Kokkos::parallel_for(
      "polydem::remap_positions_affine", Kokkos::RangePolicy<ExecSpace>(0, count),
      KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) position(i, d) = remap(position(i, d), d);
      });
}

void wrap_positions(const PeriodicBox& box, VectorView position, int count) {
  Kokkos::parallel_for(
      "polydem::wrap_positions", Kokkos::RangePolicy<ExecSpace>(0, count), KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) position(i, d) = box.wrap_coordinate(position(i, d), d);
      });
}

}  // namespace polydem
