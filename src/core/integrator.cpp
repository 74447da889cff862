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

double VelocityVerlet::initial_integrate(Particles& p, double dt, const AffineRemap& remap) const {
  const Particles particles = p;
  const Vec3 gravity = settings_.gravity;
  const double half_dt = 0.5 * dt;
  double max_speed2 = 0.0;
  Kokkos::parallel_reduce(
      "polydem::initial_integrate", Kokkos::RangePolicy<ExecSpace>(0, p.size()),
      KOKKOS_LAMBDA(const int i, double& speed2) {
        half_kick(particles, i, half_dt, gravity);
        const Vec3 v = load3(particles.velocity, i);
        for (int d = 0; d < 3; ++d) {
          const double drifted = particles.position(i, d) + dt * v[d];
          particles.position(i, d) = remap.changed ? remap(drifted, d) : drifted;
          particles.force(i, d) = 0.0;  // spent: the next force pass adds into zero
          particles.torque(i, d) = 0.0;
        }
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
