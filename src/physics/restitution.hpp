#pragma once
//! The damping constant that gives a chosen coefficient of restitution for the Hertzian
//! viscoelastic contact F = max(0, K δ^{3/2} + α sqrt(m* K) δ^{1/4} δ̇) (K = 4/3 E* sqrt(R*);
//! LAMMPS's `damping tsuji` form with `limit_damping`).
//!
//! Scaling δ and t by the impact speed makes the contact equation free of every parameter but α
//! (x'' = min(0, −x^{3/2} − α x^{1/4} x'), x(0) = 0, x'(0) = 1, e = −x'(t_end)), so e depends on α alone:
//! independent of impact speed, sizes, masses and stiffness. Tsuji et al.'s polynomial
//! α(e) (physics/hertz_mindlin.hpp) is a fit of that relation that is off by a lot with the
//! secant stiffness as LAMMPS uses it (e = 0.5 in gives e = 0.616 out, measured); polydem
//! therefore solves the scaled equation numerically and inverts it by bisection, so the
//! restitution asked for is the one obtained (to about 1e-6).
namespace polydem::physics {

//! e of the scaled contact equation for damping constant α ≥ 0 (RK4, 1e-4 scaled time step).
double restitution_for_damping(double alpha);

//! The α ≥ 0 with restitution_for_damping(α) = e, for 0 < e ≤ 1 (α = 0 at e = 1).
double damping_for_restitution(double e);

//! The e to give LAMMPS's `damping tsuji` (which applies the polynomial) so that it uses the same
//! α as polydem does for restitution e: solves tsuji_alpha(e_lammps) = damping_for_restitution(e).
double lammps_tsuji_equivalent_restitution(double e);

}  // namespace polydem::physics
