#include "protocol/stress_servo_module.hpp"

#include <algorithm>
#include <cmath>

#include "core/fenced_clock.hpp"
#include "physics/contact_statistics.hpp"

namespace polydem::app {

IsotropicServo::IsotropicServo(const IsotropicServoSettings& settings, std::shared_ptr<const ContactModule> contacts)
    : settings_(settings), contacts_(std::move(contacts)) {}

void IsotropicServo::setup(SimulationState&) { converged_ = false; }

void IsotropicServo::after_setup(SimulationState& state) { control(state); }

void IsotropicServo::control(SimulationState& state) {
  const physics::StressSums sums = contacts_->stress_sums(state);
  const double volume = state.box.volume();
  const double p = (sums.force_branch[0][0] + sums.force_branch[1][1] + sums.force_branch[2][2]) / (3.0 * volume);
  const double stiffness = sums.stiffness_branch2 / (3.0 * volume);
  const double max_rate = physics::servo_max_strain_rate(settings_.servo, settings_.density, settings_.sizes.d_max);
  const double settle_rate =
      physics::servo_settle_strain_rate(settings_.servo, settings_.density, settings_.sizes.d_max);
  double rate = -max_rate;
  if (stiffness > 0.0) {
    const double longest = std::max({state.box.length[0], state.box.length[1], state.box.length[2]});
    // φ only sets the wave speed; the cell's solid fraction changes slowly, so the last measured
    // value (or a dense guess before the first check) is good enough.
    const double phi = last_.solid_fraction > 0.0 ? last_.solid_fraction : 0.6;
    const double tau = physics::servo_relaxation_time(settings_.servo, stiffness, phi, settings_.density, longest);
    rate = physics::servo_strain_rate(settings_.servo, p, stiffness, tau, max_rate, settle_rate);
  }
  state.box.strain_rate = Vec3{{rate, rate, rate}};
}

bool IsotropicServo::in_equilibrium(const SimulationState& state) {
  StrainReference unused;
  unused.length = state.box.length;
  unused.volume = state.box.volume();
  last_ = measure(state, *contacts_, settings_.sizes, unused, settings_.density, false);
  const EquilibriumCriteria& c = settings_.criteria;
  const double target = settings_.servo.target_stress;
  return std::fabs(last_.p - target) <= c.stress_tolerance * target && last_.unbalanced_force <= c.unbalanced_force &&
         last_.kinetic_energy <= c.kinetic_energy * target * state.box.volume();
}

StepReads IsotropicServo::reads_of_step(const SimulationState& state) const {
  const std::int64_t step = state.step + 1;
  // A command reads the stress; an equilibrium check also the kinetic energy (and converging
  // there ends the stage, after which the driver reports that check).
  const bool check = step % settings_.check_interval == 0;
  return StepReads{check || step % settings_.control_interval == 0, check};
}

void IsotropicServo::end_of_step(SimulationState& state) {
  const bool command = state.step % settings_.control_interval == 0, check = state.step % settings_.check_interval == 0;
  if (!command && !check) return;
  FencedClock clock;
  if (command) control(state);
  if (check && in_equilibrium(state)) {
    converged_ = true;
    state.box.strain_rate = Vec3{{0.0, 0.0, 0.0}};
  }
  command_seconds_ += clock.lap();
}

}  // namespace polydem::app
