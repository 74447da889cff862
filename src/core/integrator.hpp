#pragma once
//! Velocity-Verlet for the translation and rotation of spheres (LAMMPS nve/sphere):
//!   initial_integrate: v += dt/2 (F/m + g);  x += dt v;  ω += dt/2 T/I;  F = T = 0
//!   (forces are recomputed: they are cleared in this sweep, one sweep over memory fewer than
//!   a separate clear; ghosts, which this does not touch, are cleared by the caller)
//!   final_integrate:   v += dt/2 (F/m + g);  ω += dt/2 T/I
//! (app::Simulation folds a final kick that nothing reads into the next initial sweep.)
//! Frozen particles keep their prescribed v and ω and still move by v. Orientation is not
//! tracked: spheres are isotropic.
#include "core/box.hpp"
#include "core/particles.hpp"

namespace polydem {

struct IntegratorSettings {
  Vec3 gravity{{0.0, 0.0, 0.0}};  //!< uniform acceleration (m/s^2)
};

class VelocityVerlet {
 public:
  explicit VelocityVerlet(IntegratorSettings settings = {}) : settings_(settings) {}
  //! Returns the largest speed |v| of the drift (before any remap), so that dt times it bounds
  //! how far any particle moved (the neighbor rebuild check's cheap bound).
  double initial_integrate(Particles& particles, double dt) const {
    return initial_integrate(particles, dt, AffineRemap());
  }
  //! The first half of the step and then the box's affine remap of every position, in one sweep
  //! over the particles (the same operations as initial_integrate and remap_positions_affine).
  //! `finish_last_step`: the previous step's final half kick was left out (nothing read its
  //! velocities) and is done here first, in the same sweep: the same operations, one sweep over
  //! memory fewer.
  double initial_integrate(Particles& particles, double dt, const AffineRemap& remap,
                           bool finish_last_step = false) const;
  void final_integrate(Particles& particles, double dt) const;
  const IntegratorSettings& settings() const { return settings_; }

 private:
  IntegratorSettings settings_;
};

}  // namespace polydem
