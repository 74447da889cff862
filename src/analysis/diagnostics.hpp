#pragma once
//! The macro and micro measures of the quasi-static study, from the current state:
//! stress (Love–Weber), strains, packing, coordination, rattlers, inertial numbers, fabric.
//! Compression positive throughout, as in soil mechanics; z is the axial direction.
#include <string>
#include <vector>

#include "run/contact_module.hpp"
#include "core/particles.hpp"

namespace polydem::app {

//! Diameters of the sample (fixed during a run), by solid volume where stated.
struct SizeStatistics {
  double d_min = 0.0, d_max = 0.0;
  double d50 = 0.0;                //!< median by volume: half the solid volume is in smaller particles
  double d_volume_mean = 0.0;      //!< Σ V d / Σ V over all particles
};
SizeStatistics size_statistics(const HostParticles& particles);

//! The reference state that strains are measured from (the start of a stage or of the run).
struct StrainReference {
  Vec3 length{{1.0, 1.0, 1.0}};
  double volume = 1.0;
};

struct Diagnostics {
  double axial_strain = 0.0;       //!< ε1 = −ln(L_z / L_z,ref)
  double volumetric_strain = 0.0;  //!< εv = −ln(V / V_ref)
  double stress[3][3] = {};        //!< σ (Pa), symmetric part of (1/V) Σ f ⊗ l (+ kinetic part if asked)
  double principal[3] = {};        //!< σ1 ≥ σ2 ≥ σ3
  double p = 0.0;                  //!< tr σ / 3
  double q = 0.0;                  //!< σ_zz − (σ_xx + σ_yy)/2: σ1 − σ3 in axisymmetric triaxial
  double q_invariant = 0.0;        //!< sqrt(3 J2)
  double eta = 0.0;                //!< q / p
  double solid_fraction = 0.0;     //!< φ
  double contacts = 0.0;
  double coordination = 0.0;       //!< Z = 2C / N
  //! Z_mech = (2C − N1) / (N − N0 − N1) (Thornton 2000): particles with 0 or 1 contacts carry no
  //! stable load; one pass removes them and the one contact each 1-contact particle had.
  double mechanical_coordination = 0.0;
  double non_rattler_fraction = 0.0;  //!< f_NR: fraction with at least 4 contacts
  double kinetic_energy = 0.0;        //!< Σ ½ m v² + ½ I ω² (streaming velocities)
  double unbalanced_force = 0.0;      //!< mean |F_net| over touching particles / mean contact force
  double max_overlap = 0.0;           //!< max δ / min(r_i, r_j)
  double fabric_deviator = 0.0;       //!< sqrt(3/2 Φ':Φ') of Φ = <n ⊗ n>
  double strain_rate_axial = 0.0;     //!< |ε̇_zz| (1/s)
  //! I = ε̇ d sqrt(ρ / p) with ε̇ the axial strain rate, for three choices of d: d_max, d50 and
  //! the volume-weighted mean diameter of the particles with at least 2 contacts.
  double inertial_dmax = 0.0, inertial_d50 = 0.0, inertial_dbar = 0.0;
  double diameter_bar = 0.0;          //!< d̄: volume-weighted mean diameter of particles with >= 2 contacts
  double affine_stiffness = 0.0;      //!< K = Σ k l² / (3V), dp/dε per axis (Pa)
};

Diagnostics measure(const SimulationState& state, const ContactModule& contacts, const SizeStatistics& sizes,
                    const StrainReference& reference, double density, bool kinetic_stress);

//! Column names and values for the time series (thermo.csv), in a fixed order.
const std::vector<std::string>& diagnostic_columns();
std::vector<double> diagnostic_values(const Diagnostics& d);

}  // namespace polydem::app
