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
//!
//! Reading every build position each step costs a sweep over memory that nothing else in the
//! step touches (~8 % of a step at N = 1e5 on one core). So the check first updates an upper
//! bound B >= max|u| from what the step did: a drift of at most `drift` = dt max|v| per particle,
//! then the affine remap with stretches s_d, take u ← s ⊙ (u + dt v), so
//!     B ← max(1, max_d s_d) (B + drift).
//! Only when 2 B + closure could exceed the skin is max|u| measured (and B reset to it). The
//! bound carries a margin for round-off, so a rebuild happens at exactly the steps the measured
//! check alone would give.
#include <limits>

#include "core/box.hpp"
#include "core/particles.hpp"

namespace polydem::neighbor {

struct RebuildCheck {
  //! largest non-affine displacement since the build (m); an upper bound of it when not `measured`
  double max_displacement = 0.0;
  bool measured = true;           //!< max_displacement measured from the positions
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
  //! the first build or when the particle count changed. `drift`: an upper bound of how far any
  //! particle moved since the previous check, before the box's affine remap (dt max|v| of the
  //! one step between them); infinite (unknown) makes the check measure.
  RebuildCheck check(const Particles& particles, const PeriodicBox& box,
                     double drift = std::numeric_limits<double>::infinity());
  bool needs_rebuild(const Particles& particles, const PeriodicBox& box,
                     double drift = std::numeric_limits<double>::infinity()) {
    return check(particles, box, drift).rebuild;
  }
  long long builds() const { return builds_; }  //!< record_build calls (the rebuild count)
  long long measurements() const { return measurements_; }  //!< checks that read the positions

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
  double displacement_bound_ = std::numeric_limits<double>::infinity();  //!< B, at bound_box_
  PeriodicBox bound_box_;
  long long measurements_ = 0;
};

}  // namespace polydem::neighbor
