#pragma once
//! Sums over the current contacts that the macroscopic measures are made of: the Love–Weber
//! stress, the fabric of contact normals, force magnitudes and the affine stiffness. One device
//! reduction over the list slots, using the forces of the last force pass.
#include "physics/contact_forces.hpp"

namespace polydem::physics {

struct ContactSums {
  double contacts = 0.0;
  //! Σ_c f_c ⊗ l_c (N·m): f_c the force on i, l_c = x_i − x_j through the periodic image.
  //! Divided by the volume it is the contact stress, compression positive.
  double force_branch[3][3] = {};
  double normal_normal[3][3] = {};  //!< Σ_c n_c ⊗ n_c (fabric numerator)
  double normal_force = 0.0;        //!< Σ_c |f_n|
  double force = 0.0;               //!< Σ_c |f_c|
  //! Σ_c k_c |l_c|² with k_c the Hertz tangent stiffness 3/2 · (4/3) E* a: the affine estimate
  //! of the packing's stiffness, dp/dε = Σ k l² / (3 V) for an isotropic strain ε per axis.
  double stiffness_branch2 = 0.0;
};

ContactSums contact_sums(const ContactForces& forces, const Particles& particles, const PeriodicBox& box);

//! What a stress servo reads of the contacts at each command: the Love–Weber numerator and the
//! affine stiffness, the same quantities as in ContactSums (equal to them up to the order of the
//! sums) at about three quarters of its cost (measured: perf/RESULTS.md, "Triaxial stage"; the
//! gathers of j's position dominate both): no fabric, no force magnitudes, no contact count.
struct StressSums {
  double force_branch[3][3] = {};  //!< Σ_c f_c ⊗ l_c (N·m), as ContactSums::force_branch
  double stiffness_branch2 = 0.0;  //!< Σ_c k_c |l_c|², as ContactSums::stiffness_branch2
};

StressSums stress_sums(const ContactForces& forces, const Particles& particles, const PeriodicBox& box);

//! Sums over particles of what their contact counts say (rattlers, non-rattlers, net force).
struct ConnectivitySums {
  double particles = 0.0;
  double with_0 = 0.0, with_1 = 0.0, at_least_2 = 0.0, at_least_4 = 0.0;
  double net_force = 0.0;                      //!< Σ_i |F_i| over particles with contacts
  double volume_at_least_2 = 0.0;              //!< Σ V_i over particles with >= 2 contacts
  double volume_diameter_at_least_2 = 0.0;     //!< Σ V_i d_i over them
};

//! F·n of each contact record (n = branch / |branch|, from j to i): > 0 compressive. Its
//! distribution over the contacts is the normal-force PDF of the diagnostics.
Kokkos::View<double*, MemSpace> normal_force_magnitudes(const ContactRecords& records);

ConnectivitySums connectivity_sums(const Kokkos::View<int*, MemSpace>& contact_counts, const Particles& particles);

}  // namespace polydem::physics
