#pragma once
//! Simplified Hertz–Mindlin contact with viscoelastic damping and Coulomb friction, as small
//! inline functions over plain parameter and state structs. The loops that apply them are in
//! contact_forces.cpp. Conventions follow LAMMPS `pair_style granular` (29 Sep 2021)
//! `hertz/material E e ν tangential mindlin NULL x_γt μ damping tsuji`, so that with
//! TangentialUpdate::lammps2021 the forces agree with it to round-off (tests/test_lammps_peer.cpp);
//! the default update of the tangential spring is the time-consistent one (TangentialUpdate):
//!   n = (x_i − x_j)/|x_i − x_j| points from j to i; δ = r_i + r_j − |x_i − x_j| > 0 is contact;
//!   R* = r_i r_j/(r_i + r_j), m* = m_i m_j/(m_i + m_j), a = sqrt(R* δ).
#include "core/types.hpp"
#include "physics/material.hpp"
#include "physics/restitution.hpp"

namespace polydem::physics {

//! How the tangential spring is advanced over a step (README, "Contacts"; tests/test_rolling.cpp).
//! Velocity Verlet evaluates the forces of step n+1 at the positions x^{n+1} with the velocities
//! of the half step v^{n+1/2}, ω^{n+1/2}, since x^{n+1} − x^n = Δt v^{n+1/2} exactly.
//! time_consistent (default): the increment Δt·v_t is formed at the time level of those
//!   velocities, in the tangent plane of the mid-step normal n^{n+1/2} (from the branch vector
//!   l^{n+1} − ½Δt v_rel^{n+1/2}, with contact-point lever arms r − δ/2 there), and carried into
//!   the plane of n^{n+1}; the stored spring is carried from the previous plane into the new one
//!   by the tilt of the normal and by the twist of the contact frame about it, at the rate
//!   n·(a_i ω_i + a_j ω_j)/(a_i + a_j) (a = r − δ/2: the rate at which the contact frame turns
//!   about n when the spheres roll on each other without slip, and ω itself for a rigid rotation of
//!   the pair). Objective under a rigid rotation of the pair, and a rolling contact accumulates no
//!   spring (Vyas et al., Comput. Phys. Commun. 310, 109524, 2025, on the increment; the twist is
//!   what their fix leaves out and what a fine sphere rolling in a groove between two large
//!   ones needs).
//! lammps2021: LAMMPS `pair granular` of 29 Sep 2021: v_t from the half-step velocities with the
//!   full-step normal and full radii, the spring projected on the new plane and rescaled (skipped
//!   while its normal part is negligible), no twist. Kept so that tests/test_lammps_peer.cpp
//!   proves the rest of the law bit for bit against Debian's LAMMPS; it spuriously loads the
//!   torque-free part of the springs of a grain that rolls on two contacts (≈ V θ̇ Δt²/2 per step).
enum class TangentialUpdate : int { time_consistent = 0, lammps2021 = 1 };

//! Device-side parameters (flattened from the material on the host).
struct HertzMindlinParams {
  double normal_modulus = 0.0;      //!< 4/3 E*: F_n,el = (4/3) E* a δ           (Hertz 1882)
  double tangential_modulus = 0.0;  //!< 8 G*:   k_t = 8 G* a                     (Mindlin 1949)
  double damping_alpha = 0.0;       //!< α: η_n = α sqrt(m* k_n), k_n = (4/3) E* a (restitution.hpp)
  double tangential_damping = 0.0;  //!< x_γt: η_t = x_γt η_n
  double friction = 0.0;            //!< Coulomb μ
  TangentialUpdate tangential_update = TangentialUpdate::time_consistent;
};

//! Tsuji et al. (Powder Technol. 71, 1992) fit of the damping ratio that gives restitution e for
//! a Hertzian viscoelastic contact (the polynomial LAMMPS uses for `damping tsuji`).
KOKKOS_INLINE_FUNCTION double tsuji_alpha(double e) {
  return 1.2728 - 4.2783 * e + 11.087 * e * e - 22.348 * e * e * e + 27.467 * e * e * e * e -
         18.022 * e * e * e * e * e + 4.8218 * e * e * e * e * e * e;
}

//! Flattens the material into kernel parameters. α is solved from the restitution exactly
//! (physics/restitution.hpp), not taken from the Tsuji fit.
inline HertzMindlinParams make_hertz_mindlin_params(
    const ElasticMaterial& material, double restitution, double tangential_damping, double friction,
    TangentialUpdate tangential_update = TangentialUpdate::time_consistent) {
  HertzMindlinParams p;
  p.tangential_update = tangential_update;
  p.normal_modulus = 4.0 / 3.0 * material.effective_modulus();
  p.tangential_modulus = 8.0 * material.effective_shear_modulus();
  p.damping_alpha = damping_for_restitution(restitution);
  p.tangential_damping = tangential_damping;
  p.friction = friction;
  return p;
}

//! Hertz secant stiffness k_n = F_n,el / δ = (4/3) E* sqrt(R* δ).
KOKKOS_INLINE_FUNCTION double hertz_secant_stiffness(const HertzMindlinParams& p, double effective_radius,
                                                     double overlap) {
  return p.normal_modulus * math::sqrt(effective_radius * overlap);
}

//! Elastic Hertz normal force magnitude F_n = (4/3) E* sqrt(R*) δ^{3/2}.
KOKKOS_INLINE_FUNCTION double hertz_normal_force(const HertzMindlinParams& p, double effective_radius,
                                                 double overlap) {
  return hertz_secant_stiffness(p, effective_radius, overlap) * overlap;
}

//! Geometry and kinematics of one contact, computed by the loop from the two particles.
struct ContactKinematics {
  Vec3 normal;              //!< unit, from j to i
  double distance;          //!< |x_i − x_j|
  double overlap;           //!< δ
  double radius_i, radius_j;
  double effective_radius;  //!< R*
  double effective_mass;    //!< m*
  Vec3 relative_velocity;   //!< v_i − v_j of the centres (with the affine field difference)
  Vec3 angular_velocity_i, angular_velocity_j;
};

//! What one contact does to its two spheres. The force on j is −force_on_i.
struct ContactResult {
  Vec3 force_on_i;
  Vec3 torque_on_i;
  Vec3 torque_on_j;
  bool sliding;
};

//! Keeps the stored tangential displacement in the current tangent plane as the contact rotates:
//! remove its normal component and rescale to the old magnitude. As in LAMMPS, the projection is
//! skipped while the normal component is negligible (|h·n| k_t ≤ 1e-10 μ|F_n|).
//! Written without branches (both outcomes computed, one selected: the same values as the
//! branching form) so that a loop over contacts vectorises (contact_forces.cpp, host pass).
KOKKOS_FORCEINLINE_FUNCTION void rotate_into_tangent_plane(Vec3& displacement, const Vec3& normal,
                                                      double tangential_stiffness, double force_limit) {
  const double normal_part = dot(displacement, normal);
  const bool negligible = math::fabs(normal_part) * tangential_stiffness <= 1e-10 * force_limit;
  const double before = math::sqrt(norm2(displacement));
  const Vec3 projected = displacement - normal_part * normal;
  const double after = math::sqrt(norm2(projected));
  const double scale = after > 0.0 ? before / (after > 0.0 ? after : 1.0) : 0.0;
  const Vec3 rotated = scale * projected;
  for (int d = 0; d < 3; ++d) displacement[d] = negligible ? displacement[d] : rotated[d];
}

//! The time-consistent update's carry of the stored spring from the previous step's tangent
//! plane into that of `normal`: the tilt (remove the normal part, keep the length: the spring
//! lies in the previous plane, so this is the rotation between the two normals to second order
//! in their angle), then the twist about the normal by `twist_angle`, as the Cayley rotation
//! (1 − 2τ²) h + 2τ (1 − τ²) n × h, τ = twist_angle/2: the Cayley rotation ((1 − τ²) h + 2τ n × h)/(1 + τ²)
//! to O(τ⁴), so the length is kept to 2τ⁴ (a twist of a step is ~1e-4 rad: round-off) without
//! trigonometry or a division.
KOKKOS_FORCEINLINE_FUNCTION void carry_into_tangent_plane(Vec3& displacement, const Vec3& normal,
                                                          double twist_angle) {
  const double before2 = norm2(displacement);
  const Vec3 projected = displacement - dot(displacement, normal) * normal;
  const double after2 = norm2(projected);
  const double scale = after2 > 0.0 ? math::sqrt(before2 / (after2 > 0.0 ? after2 : 1.0)) : 0.0;
  const double tau = 0.5 * twist_angle, tau2 = tau * tau;
  const Vec3 twisted = (1.0 - 2.0 * tau2) * projected + (2.0 * tau * (1.0 - tau2)) * cross(normal, projected);
  displacement = scale * twisted;
}

//! The slip of the contact points at the mid-step (time-consistent update), carried into the
//! plane of the current normal, and the twist rate of the contact frame there.
struct MidStepSlip {
  Vec3 slip;          //!< v_t^{n+1/2}, in the current tangent plane
  double twist_rate;  //!< n^{n+1/2}·(a_i ω_i + a_j ω_j)/(a_i + a_j)
};

//! `half_dt` = ½Δt puts the geometry at the time level of the velocities (0: at the current one,
//! for the set-up pass and the contact records, which advance nothing).
KOKKOS_FORCEINLINE_FUNCTION MidStepSlip mid_step_slip(const ContactKinematics& c, double half_dt) {
  const Vec3 branch = c.distance * c.normal - half_dt * c.relative_velocity;  // l^{n+1/2}
  const double distance = math::sqrt(norm2(branch));
  const double inverse_distance = 1.0 / distance;
  const Vec3 normal = inverse_distance * branch;
  // Contact-point lever arms: the middle of the overlap, a_i + a_j = |l|, so that a rigid rotation
  // of the pair has no slip, and F_t·v_t is the power of the force and torques (r − δ/2 arms).
  const double half_overlap = 0.5 * (c.radius_i + c.radius_j - distance);
  const Vec3 spin = (c.radius_i - half_overlap) * c.angular_velocity_i + (c.radius_j - half_overlap) * c.angular_velocity_j;
  const Vec3 slip_mid = c.relative_velocity - dot(c.relative_velocity, normal) * normal + cross(normal, spin);
  MidStepSlip m;
  m.slip = slip_mid - dot(slip_mid, c.normal) * c.normal;
  m.twist_rate = dot(normal, spin) * inverse_distance;
  return m;
}

//! One step of the contact law. `displacement` is the elastic tangential displacement of i's
//! contact point relative to j's (the per-contact history); it is advanced by dt only when
//! `advance_history` (not in the set-up force pass before a run, as in LAMMPS).
template <TangentialUpdate update>
KOKKOS_FORCEINLINE_FUNCTION ContactResult hertz_mindlin_with(const HertzMindlinParams& p, const ContactKinematics& c,
                                                             Vec3& displacement, double dt, bool advance_history) {
  const Vec3& n = c.normal;
  // Normal: elastic Hertz plus viscous damping on the normal relative velocity. A non-cohesive
  // contact cannot pull: the total is clamped at zero when damping would make it attractive
  // while the spheres separate (LAMMPS: the `limit_damping` keyword).
  const double contact_radius = math::sqrt(c.effective_radius * c.overlap);  // a
  const double k_n = p.normal_modulus * contact_radius;                       // secant stiffness
  const double normal_speed = dot(c.relative_velocity, n);
  const double damping_normal = p.damping_alpha * math::sqrt(c.effective_mass * k_n);
  const double normal_force = math::fmax(0.0, k_n * c.overlap - damping_normal * normal_speed);

  // Tangential: Mindlin spring k_t = 8 G* a on the stored displacement, damping, Coulomb μ|F_n|.
  const double k_t = p.tangential_modulus * contact_radius;
  const double damping_tangential = p.tangential_damping * damping_normal;
  const double force_limit = p.friction * math::fabs(normal_force);
  Vec3 tangential_velocity;
  if (update == TangentialUpdate::lammps2021) {
    // Relative tangential velocity of the contact points (rotation about the centres, full radii).
    const Vec3 tangential_centres = c.relative_velocity - normal_speed * n;
    const Vec3 spin_sum = c.radius_i * c.angular_velocity_i + c.radius_j * c.angular_velocity_j;
    tangential_velocity = tangential_centres + cross(n, spin_sum);
    if (advance_history) {
      rotate_into_tangent_plane(displacement, n, k_t, force_limit);
      displacement = displacement + dt * tangential_velocity;
    }
  } else {
    const MidStepSlip m = mid_step_slip(c, advance_history ? 0.5 * dt : 0.0);
    tangential_velocity = m.slip;
    if (advance_history) {
      carry_into_tangent_plane(displacement, n, dt * m.twist_rate);
      displacement = displacement + dt * tangential_velocity;
    }
  }
  const Vec3 trial_force = -k_t * displacement - damping_tangential * tangential_velocity;
  const double magnitude2 = norm2(trial_force);
  // Slide: the force moves onto the Coulomb cone and the spring keeps the displacement that this
  // force implies, h = −(F_t + η_t v_t)/k_t. A contact without a spring has no friction. (Both
  // outcomes computed and one selected, as above: magnitude2 > 0 wherever the slide is taken.)
  const bool sliding = magnitude2 > force_limit * force_limit;
  const bool has_spring = norm2(displacement) != 0.0;
  const double scale = force_limit / math::sqrt(sliding ? magnitude2 : 1.0);
  const Vec3 cone_force = scale * trial_force;
  const Vec3 slid_displacement = (-1.0 / k_t) * (cone_force + damping_tangential * tangential_velocity);
  Vec3 tangential_force;
  for (int d = 0; d < 3; ++d) {
    tangential_force[d] = sliding ? (has_spring ? cone_force[d] : 0.0) : trial_force[d];
    if (advance_history) displacement[d] = sliding && has_spring ? slid_displacement[d] : displacement[d];
  }

  ContactResult r;
  r.force_on_i = normal_force * n + tangential_force;
  // Torques about each centre from the tangential force at the contact point (lever arm r − δ/2).
  const Vec3 moment = cross(n, tangential_force);
  r.torque_on_i = -(c.radius_i - 0.5 * c.overlap) * moment;
  r.torque_on_j = -(c.radius_j - 0.5 * c.overlap) * moment;
  r.sliding = sliding;
  return r;
}

//! The law with the parameters' tangential update (a loop over many contacts may pick the
//! instantiation once, outside it).
KOKKOS_FORCEINLINE_FUNCTION ContactResult hertz_mindlin(const HertzMindlinParams& p, const ContactKinematics& c,
                                                   Vec3& displacement, double dt, bool advance_history) {
  return p.tangential_update == TangentialUpdate::lammps2021
             ? hertz_mindlin_with<TangentialUpdate::lammps2021>(p, c, displacement, dt, advance_history)
             : hertz_mindlin_with<TangentialUpdate::time_consistent>(p, c, displacement, dt, advance_history);
}

}  // namespace polydem::physics
