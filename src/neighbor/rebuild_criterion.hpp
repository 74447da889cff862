#pragma once
//! When a Verlet list built with a skin must be rebuilt, for a periodic box that deforms.
//!
//! The list holds every pair with distance < r_i + r_j + skin at the build. A pair left out can
//! come into contact (distance < r_i + r_j) only by closing more than the skin. Its distance now
//! is at least (affine image of its build distance) − |u_i| − |u_j|, where u is the non-affine
//! displacement: the current position minus the build position mapped affinely into the current
//! box (minimum image). The affine image of a distance D is at least s D with
//! s = min_d L_d / L_d(build) (stretches s_d >= s along every axis). The tightest pair left out
//! has D = r_i + r_j + skin, so no contact is missed while
//!     (1 − s) (2 r_max + skin) + 2 max|u| <= skin      (1 − s taken as 0 when the box grows).
//! That is "no particle moved more than skin/2" when the box is fixed; the strain term spends
//! the same skin, so the two are combined by adding them, which is conservative.
#include "core/box.hpp"
#include "core/particles.hpp"

namespace polydem::neighbor {

struct RebuildCheck {
  double max_displacement = 0.0;  //!< largest non-affine displacement since the build (m)
  double strain_closure = 0.0;    //!< (1 − s) (2 r_max + skin): largest affine closing (m)
  bool rebuild = true;            //!< 2 max_displacement + strain_closure > skin
};

//! The state recorded at the last build, everything check() uses (for checkpoints).
struct RebuildReference {
  VectorView position;        //!< positions right after the build (current particle order)
  PeriodicBox box;            //!< the box at the build
  double skin = 0.0;          //!< skin of the list (m)
  double max_cutoff = 0.0;    //!< 2 r_max + skin at the build
  long long builds = 0;       //!< builds so far
};

class RebuildCriterion {
 public:
  //! Stores the reference state right after a build (after any permutation of the particles).
  void record_build(const Particles& particles, const PeriodicBox& box, double skin);
  //! Whether the list built at the last record_build can miss a contact now. Always true before
  //! the first build or when the particle count changed.
  RebuildCheck check(const Particles& particles, const PeriodicBox& box) const;
  bool needs_rebuild(const Particles& particles, const PeriodicBox& box) const {
    return check(particles, box).rebuild;
  }
  long long builds() const { return builds_; }  //!< record_build calls (the rebuild count)

  //! What was recorded at the last build (the position View is shared, not copied).
  RebuildReference reference() const {
    return RebuildReference{reference_position_, reference_box_, skin_, max_cutoff_, builds_};
  }
  //! Continue from a saved reference (restart): check() then answers as it did when it was saved.
  void restore(const RebuildReference& saved);

 private:
  VectorView reference_position_;
  PeriodicBox reference_box_;
  double skin_ = 0.0;
  double max_cutoff_ = 0.0;
  long long builds_ = 0;
};

}  // namespace polydem::neighbor
