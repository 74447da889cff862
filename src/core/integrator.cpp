#include "core/integrator.hpp"

#include <cmath>

namespace polydem {

namespace {
//! Half kick of v and ω from the current force and torque (frozen particles keep theirs).
KOKKOS_INLINE_FUNCTION void half_kick(const Particles& p, int i, double half_dt, const Vec3& gravity) {
  if (p.flags(i) & particle_flag::frozen) return;
  const double dt_over_m = half_dt / p.mass(i);
  const double dt_over_inertia = p.flags(i) & particle_flag::fixed_rotation ? 0.0 : half_dt / p.inertia(i);
  for (int d = 0; d < 3; ++d) {
    p.velocity(i, d) += dt_over_m * p.force(i, d) + half_dt * gravity[d];
    p.angular_velocity(i, d) += dt_over_inertia * p.torque(i, d);
  }
}
}  // namespace

double VelocityVerlet::initial_integrate(Particles& p, double dt, const AffineRemap& remap,
                                         bool finish_last_step) const {
  const Particles particles = p;
  const Vec3 gravity = settings_.gravity;
  const double half_dt = 0.5 * dt;
  const int kicks = finish_last_step ? 2 : 1;
  double max_speed2 = 0.0;
  // half_kick()'s operations (twice when finishing the last step: F is still F(t)), with the
  // state loaded once and stored once: every load is ahead of every store, so nothing is
  // reloaded for fear of aliasing (the sweep had been ~12 % of a one-thread step).
  Kokkos::parallel_reduce(
      "polydem::initial_integrate", Kokkos::RangePolicy<ExecSpace>(0, p.size()),
      KOKKOS_LAMBDA(const int i, double& speed2) {
        const int flags = particles.flags(i);
        Vec3 v = load3(particles.velocity, i);
        if (!(flags & particle_flag::frozen)) {
          Vec3 spin = load3(particles.angular_velocity, i);
          const Vec3 force = load3(particles.force, i), torque = load3(particles.torque, i);
          const double dt_over_m = half_dt / particles.mass(i);
          const double dt_over_inertia =
              flags & particle_flag::fixed_rotation ? 0.0 : half_dt / particles.inertia(i);
          for (int k = 0; k < kicks; ++k)
            for (int d = 0; d < 3; ++d) {
              v[d] += dt_over_m * force[d] + half_dt * gravity[d];
              spin[d] += dt_over_inertia * torque[d];
            }
          store3(particles.velocity, i, v);
          store3(particles.angular_velocity, i, spin);
        }
        Vec3 x = load3(particles.position, i);
        for (int d = 0; d < 3; ++d) {
          const double drifted = x[d] + dt * v[d];
          x[d] = remap.changed ? remap(drifted, d) : drifted;
        }
        store3(particles.position, i, x);
        store3(particles.force, i, Vec3{{0.0, 0.0, 0.0}});  // spent: the next force pass adds into zero
        store3(particles.torque, i, Vec3{{0.0, 0.0, 0.0}});
        const double v2 = norm2(v);
        speed2 = v2 > speed2 ? v2 : speed2;
      },
      Kokkos::Max<double>(max_speed2));
  return std::sqrt(max_speed2);
}

void VelocityVerlet::final_integrate(Particles& p, double dt) const {
  const Particles particles = p;
  const Vec3 gravity = settings_.gravity;
  const double half_dt = 0.5 * dt;
  Kokkos::parallel_for(
      "polydem::final_integrate", Kokkos::RangePolicy<ExecSpace>(0, p.size()),
      KOKKOS_LAMBDA(const int i) { half_kick(particles, i, half_dt, gravity); });
}

}  // namespace polydem
