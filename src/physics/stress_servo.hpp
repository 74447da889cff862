#pragma once
//! Stress servo for the periodic cell: the control law that turns a stress error into a box strain
//! rate. Plain functions over a parameter struct; the module that applies them is in app/.
//!
//! Law (per stress-controlled axis, or all three for isotropic compression):
//!   ε̇ = clamp( (σ − σ_target) / (K τ),  −ε̇_max, +ε̇_max ),   positive ε̇ = extension,
//! with K = dσ/dε the packing's affine stiffness, Σ_c k_c l_c² / (3V) (k_c the Hertz tangent
//! stiffness of contact c, l_c its branch vector): a stress error then decays as exp(−t/τ) in the
//! affine limit. τ is a multiple of the time a stress wave takes to cross the cell,
//! τ = relaxation · L_max / c with c = sqrt(K / (φ ρ)), so the particles can follow the box
//! without the overshoot that a faster servo causes. While the stress is below half the target the
//! packing is not yet load-bearing (a loose cloud whose few transient contacts make K meaningless):
//! the box then closes at the cap, which is set from a largest inertial number,
//! ε̇_max = I_max sqrt(p/ρ)/d_max.
#include <algorithm>
#include <cmath>

namespace polydem::physics {

struct ServoParams {
  double target_stress = 1e5;       //!< σ_target (Pa), compression positive
  double max_inertial_number = 0.01;  //!< I_max: caps |ε̇| at I_max sqrt(σ_target/ρ)/d_max
  double relaxation = 5.0;          //!< τ in units of the wave crossing time L_max / c
};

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
                                double max_strain_rate) {
  // Not load-bearing yet: close the cell at the cap.
  if (!(stiffness > 0.0) || stress < 0.5 * p.target_stress) return -max_strain_rate;
  const double rate = (stress - p.target_stress) / (stiffness * relaxation_time);
  return std::clamp(rate, -max_strain_rate, max_strain_rate);
}

}  // namespace polydem::physics
