#pragma once
//! Stress servo for the periodic cell: the control law that turns a stress error into a box strain
//! rate. Plain functions over a parameter struct; the modules that apply them are in protocol/.
//!
//! Law (per stress-controlled axis, or all three for isotropic compression), positive ε̇ = extension:
//!  - below σ_t / 2 the packing is not load-bearing (a loose cloud, or one whose few transient
//!    contacts make any stiffness estimate meaningless): the box closes fast, at a rate that
//!    ramps linearly from the cap ε̇_max = I_max sqrt(σ_t/ρ)/d_max at σ = 0 down to ε̇_qs at
//!    σ_t / 2 (continuous, so that the collisional stress spikes of a fast compression only slow
//!    it down for a moment instead of switching regimes back and forth);
//!  - above σ_t / 2, ε̇ = sign(σ − σ_t) · min(ε̇_qs, max(|σ − σ_t|/(K τ), ε̇_qs |σ − σ_t| / (band σ_t))),
//!    with ε̇_qs = I_qs sqrt(σ_t/ρ)/d_max a quasi-static rate (I_qs = 1e-3 by default).
//! K = Σ_c k_c l_c² / (3V) is the packing's affine stiffness (k_c the Hertz tangent stiffness,
//! l_c the branch vector), τ = relaxation · L_max / c with c = sqrt(K / (φ ρ)) a few stress-wave
//! crossings: with the affine term alone a stress error decays as exp(−t/τ) in an affine packing.
//! Near jamming the real stiffness is far below the affine one (non-affine rearrangement) and
//! that term alone stalls the compaction (measured: p stuck at half the target for 50k steps),
//! so the band term keeps the approach going at a rate bounded by the quasi-static one.
#include <algorithm>
#include <cmath>

namespace polydem::physics {

struct ServoParams {
  double target_stress = 1e5;       //!< σ_target (Pa), compression positive
  double max_inertial_number = 0.01;  //!< I_max: caps |ε̇| at I_max sqrt(σ_target/ρ)/d_max
  double relaxation = 5.0;          //!< τ in units of the wave crossing time L_max / c
  double band = 0.2;                //!< relative stress error below which the rate falls off
  double settle_inertial_number = 1e-3;  //!< I_qs: the rate near the target
};

//! ε̇_qs from the quasi-static inertial number.
inline double servo_settle_strain_rate(const ServoParams& p, double density, double d_max) {
  return p.settle_inertial_number * std::sqrt(p.target_stress / density) / d_max;
}

//! ε̇_max from the inertial-number cap.
inline double servo_max_strain_rate(const ServoParams& p, double density, double d_max) {
  return p.max_inertial_number * std::sqrt(p.target_stress / density) / d_max;
}

//! τ from the affine stiffness K (Pa), solid fraction, density and the longest cell side.
inline double servo_relaxation_time(const ServoParams& p, double stiffness, double solid_fraction, double density,
                                    double longest_side) {
  const double wave_speed = std::sqrt(stiffness / (solid_fraction * density));
  return p.relaxation * longest_side / wave_speed;
}

//! The strain rate that drives `stress` toward the target (compression positive stresses).
inline double servo_strain_rate(const ServoParams& p, double stress, double stiffness, double relaxation_time,
                                double max_strain_rate, double settle_strain_rate) {
  if (stress < 0.5 * p.target_stress) {
    const double loose = std::clamp(1.0 - 2.0 * stress / p.target_stress, 0.0, 1.0);  // 1 at σ = 0
    return -(settle_strain_rate + (max_strain_rate - settle_strain_rate) * loose);
  }
  const double error = stress - p.target_stress;
  const double affine = stiffness > 0.0 ? std::fabs(error) / (stiffness * relaxation_time) : settle_strain_rate;
  const double banded = settle_strain_rate * std::fabs(error) / (p.band * p.target_stress);
  const double magnitude = std::min(settle_strain_rate, std::max(affine, banded));
  return error > 0.0 ? magnitude : -magnitude;
}

}  // namespace polydem::physics
