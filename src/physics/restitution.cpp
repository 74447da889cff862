#include "physics/restitution.hpp"

#include <cmath>
#include <stdexcept>

#include "physics/hertz_mindlin.hpp"

namespace polydem::physics {

double restitution_for_damping(double alpha) {
  // State (x, v); as in the contact law, the force is clamped at zero instead of turning
  // attractive at the end of the contact. The contact ends when x returns to 0.
  const auto acceleration = [alpha](double x, double v) {
    const double xp = x > 0.0 ? x : 0.0;
    return std::fmin(0.0, -xp * std::sqrt(xp) - alpha * std::sqrt(std::sqrt(xp)) * v);
  };
  const double h = 1e-4;
  double x = 0.0, v = 1.0;
  for (long step = 0; step < 10000000; ++step) {
    const double k1x = v, k1v = acceleration(x, v);
    const double k2x = v + 0.5 * h * k1v, k2v = acceleration(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v, k3v = acceleration(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v, k4v = acceleration(x + h * k3x, v + h * k3v);
    const double x_next = x + h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double v_next = v + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (step > 0 && x_next <= 0.0) {
      // Interpolate the separation instant within the step (linear in x).
      const double f = x / (x - x_next);
      return -(v + f * (v_next - v));
    }
    x = x_next;
    v = v_next;
    if (v <= 0.0 && x <= 0.0) return 0.0;
  }
  return 0.0;  // overdamped: the spheres never separate
}

double damping_for_restitution(double e) {
  if (!(e > 0.0 && e <= 1.0)) throw std::invalid_argument("restitution must be in (0, 1]");
  if (e == 1.0) return 0.0;
  double lo = 0.0, hi = 1.0;
  while (restitution_for_damping(hi) > e) hi *= 2.0;
  for (int it = 0; it < 60 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (restitution_for_damping(mid) > e ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double lammps_tsuji_equivalent_restitution(double e) {
  const double alpha = damping_for_restitution(e);
  // tsuji_alpha decreases monotonically on (0, 1]; bisection on it.
  double lo = 1e-6, hi = 1.0;
  if (tsuji_alpha(hi) > alpha) return hi;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (tsuji_alpha(mid) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace polydem::physics
