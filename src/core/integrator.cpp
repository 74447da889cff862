#include "core/integrator.hpp"

namespace polydem {

namespace {
//! Half kick of v and ω from the current force and torque (skipping frozen particles).
void half_kick(Particles& p, double dt, const Vec3& gravity) {
  auto v = p.velocity;
  auto w = p.angular_velocity;
  auto f = p.force;
  auto t = p.torque;
  auto m = p.mass;
  auto inertia = p.inertia;
  auto flags = p.flags;
  const double half_dt = 0.5 * dt;
  Kokkos::parallel_for(
      "polydem::half_kick", Kokkos::RangePolicy<ExecSpace>(0, p.size()), KOKKOS_LAMBDA(const int i) {
        if (flags(i) & particle_flag::frozen) return;
        const double dt_over_m = half_dt / m(i);
        const double dt_over_inertia = flags(i) & particle_flag::fixed_rotation ? 0.0 : half_dt / inertia(i);
        for (int d = 0; d < 3; ++d) {
          v(i, d) += dt_over_m * f(i, d) + half_dt * gravity[d];
          w(i, d) += dt_over_inertia * t(i, d);
        }
      });
}
}  // namespace

void VelocityVerlet::initial_integrate(Particles& p, double dt) const {
  half_kick(p, dt, settings_.gravity);
  auto x = p.position;
  auto v = p.velocity;
  Kokkos::parallel_for(
      "polydem::drift", Kokkos::RangePolicy<ExecSpace>(0, p.size()), KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) x(i, d) += dt * v(i, d);
      });
}

void VelocityVerlet::final_integrate(Particles& p, double dt) const { half_kick(p, dt, settings_.gravity); }

}  // namespace polydem
