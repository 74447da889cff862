#pragma once
//! Orthogonal, fully periodic simulation box that deforms by a diagonal (true) strain rate.
//!
//! Velocity convention ("streaming velocity"): the velocity stored for a particle is its velocity
//! relative to the homogeneous affine field u(x) = strain_rate ⊙ (x − centre). The box deformation
//! carries every position affinely (remap_positions_affine); a contact sees the full relative
//! velocity v_j − v_i + strain_rate ⊙ branch. This is LAMMPS's `fix deform remap x`, plus the
//! affine term at contacts, so periodic images need no velocity shift.
#include "core/types.hpp"

namespace polydem {

struct PeriodicBox {
  Vec3 lo{{0.0, 0.0, 0.0}};
  Vec3 length{{1.0, 1.0, 1.0}};
  Vec3 strain_rate{{0.0, 0.0, 0.0}};  //!< d ln(L_d) / dt, positive = extension (1/s)

  KOKKOS_INLINE_FUNCTION double hi(int d) const { return lo[d] + length[d]; }
  KOKKOS_INLINE_FUNCTION double centre(int d) const { return lo[d] + 0.5 * length[d]; }
  double volume() const { return length[0] * length[1] * length[2]; }

  //! The periodic image of coordinate x inside [lo, hi).
  KOKKOS_INLINE_FUNCTION double wrap_coordinate(double x, int d) const {
    double shifted = x - length[d] * math::floor((x - lo[d]) / length[d]);
    // floor() of a value just below an integer can return the next one up after rounding.
    if (shifted >= hi(d)) shifted -= length[d];
    if (shifted < lo[d]) shifted = lo[d];
    return shifted;
  }
  KOKKOS_INLINE_FUNCTION Vec3 wrap(const Vec3& x) const {
    return Vec3{{wrap_coordinate(x[0], 0), wrap_coordinate(x[1], 1), wrap_coordinate(x[2], 2)}};
  }
  //! Shortest periodic image of a separation vector (valid for |d_k| < 1.5 L_k; neighbor
  //! search guarantees cut-offs below L_k / 2).
  KOKKOS_INLINE_FUNCTION Vec3 minimum_image(const Vec3& dx) const {
    Vec3 r;
    for (int d = 0; d < 3; ++d) r[d] = dx[d] - length[d] * math::floor(dx[d] / length[d] + 0.5);
    return r;
  }
  //! Homogeneous (affine) velocity difference across a separation vector.
  KOKKOS_INLINE_FUNCTION Vec3 affine_velocity(const Vec3& dx) const {
    return Vec3{{strain_rate[0] * dx[0], strain_rate[1] * dx[1], strain_rate[2] * dx[2]}};
  }
};

//! PeriodicBox::minimum_image with the inverse box lengths computed once (per row of a pair loop)
//! instead of three divisions per pair. floor(dx · (1/L) + 1/2) and floor(dx / L + 1/2) differ
//! only for |dx| within an ulp of L/2, beyond every cut-off (the search requires L > 2 cut-offs),
//! so every pair within reach gets the same image and the same branch vector, bit for bit.
struct MinimumImage {
  Vec3 length, inverse;
  KOKKOS_INLINE_FUNCTION explicit MinimumImage(const PeriodicBox& box)
      : length(box.length), inverse{{1.0 / box.length[0], 1.0 / box.length[1], 1.0 / box.length[2]}} {}
  KOKKOS_INLINE_FUNCTION Vec3 operator()(const Vec3& dx) const {
    Vec3 r;
    for (int d = 0; d < 3; ++d) r[d] = dx[d] - length[d] * math::floor(dx[d] * inverse[d] + 0.5);
    return r;
  }
};

//! The box after time dt at its current strain rate: L_d ← L_d · exp(rate_d · dt), centre fixed.
PeriodicBox deformed(const PeriodicBox& box, double dt);

//! The affine remap of one deformation step, x' = x + (x − c)(s − 1) + Δc about the old centre c
//! (stretch s, centre shift Δc), one coordinate at a time: what remap_positions_affine applies,
//! for sweeps that fuse it with other per-particle work (VelocityVerlet::initial_integrate).
struct AffineRemap {
  Vec3 stretch_minus_one{{0.0, 0.0, 0.0}}, old_centre{{0.0, 0.0, 0.0}}, centre_shift{{0.0, 0.0, 0.0}};
  bool changed = false;  //!< false: the box did not change, x' = x
  AffineRemap() = default;
  AffineRemap(const PeriodicBox& before, const PeriodicBox& after);
  KOKKOS_INLINE_FUNCTION double operator()(double x, int d) const {
    return x + ((x - old_centre[d]) * stretch_minus_one[d] + centre_shift[d]);
  }
};

//! Affine map of positions from box `before` to box `after` (same centre-relative fractions).
void remap_positions_affine(const PeriodicBox& before, const PeriodicBox& after, VectorView position,
                            int count);

//! Wrap every position back into the primary box.
void wrap_positions(const PeriodicBox& box, VectorView position, int count);

}  // namespace polydem
