#pragma once
//! Elastic constants of the (single) particle material and the stiffness-based time step.
#include <cmath>

namespace polydem::physics {

struct ElasticMaterial {
  double shear_modulus;  //!< G (Pa)
  double poisson_ratio;  //!< ν

  double youngs_modulus() const { return 2.0 * shear_modulus * (1.0 + poisson_ratio); }
  //! Hertz effective modulus of two identical spheres: 1/E* = 2 (1 − ν²) / E  →  E* = G / (1 − ν).
  double effective_modulus() const { return youngs_modulus() / (2.0 * (1.0 - poisson_ratio * poisson_ratio)); }
  //! Mindlin effective shear modulus of two identical spheres: 1/G* = 2 (2 − ν) / G.
  double effective_shear_modulus() const { return shear_modulus / (2.0 * (2.0 - poisson_ratio)); }
};

//! Overlap, as a fraction of the diameter of the larger sphere, at which K_max is evaluated.
constexpr double timestep_reference_overlap = 0.02;

//! The stiffest contact: Hertz tangent stiffness k_n = dF_n/dδ = 2 E* sqrt(R* δ) of two spheres of
//! the largest radius (R* = r_max / 2, the largest R* any pair can have) at δ = 2 % of d_max.
inline double max_normal_stiffness(const ElasticMaterial& material, double r_max) {
  const double effective_radius = 0.5 * r_max;
  const double overlap = timestep_reference_overlap * 2.0 * r_max;
  return 2.0 * material.effective_modulus() * std::sqrt(effective_radius * overlap);
}

//! Δt = 0.1 sqrt(m_min / K_max) (the paper's rule; m_min the lightest particle).
inline double automatic_timestep(const ElasticMaterial& material, double m_min, double r_max) {
  return 0.1 * std::sqrt(m_min / max_normal_stiffness(material, r_max));
}

}  // namespace polydem::physics
