#include "protocol/triaxial_module.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/fenced_clock.hpp"
#include "physics/contact_statistics.hpp"
#include "run/rank_reduce.hpp"

namespace polydem::app {

TriaxialLoading::TriaxialLoading(const TriaxialSettings& settings, std::shared_ptr<const ContactModule> contacts)
    : settings_(settings), contacts_(std::move(contacts)) {}

void TriaxialLoading::setup(SimulationState& state) {
  reference_z_ = state.box.length[2];
  start_ = std::chrono::steady_clock::now();
  quality_ = ServoQuality{};
  integral_rate_[0] = integral_rate_[1] = 0.0;
  interval_fixed_ = settings_.control_interval > 0;
  interval_ = interval_fixed_ ? settings_.control_interval : 10;
  if (settings_.diameter_at_start) {
    // The contact module's set-up, before this one, has built the lists (from a restart's pair
    // records too), so d̄ is that of the stage's start on any rank count.
    if (!contacts_->contacts_current())
      throw std::logic_error("triaxial: d at the stage's start asked for before the contacts were built");
    start_from_diameter(settings_.diameter_at_start(state));
  }
  // The axial rate from the start; the lateral servo's first command once forces exist.
  state.box.strain_rate = Vec3{{0.5 * settings_.axial_strain_rate, 0.5 * settings_.axial_strain_rate,
                                -settings_.axial_strain_rate}};
}

void TriaxialLoading::after_setup(SimulationState& state) { control(state); }

void TriaxialLoading::start_from_diameter(double d) {
  diameter_ = d;
  settings_.axial_strain_rate = settings_.axial_strain_rate_for(d);
}

void TriaxialLoading::control(SimulationState& state) {
  PeriodicBox& box = state.box;
  const double axial_rate = -settings_.axial_strain_rate;  // compression shortens z
  if (settings_.lateral == "constant_volume") {
    box.strain_rate = Vec3{{-0.5 * axial_rate, -0.5 * axial_rate, axial_rate}};
    return;
  }
  const physics::StressSums sums = contacts_->stress_sums(state);
  const double volume = box.volume();
  double sigma[3];
  for (int d = 0; d < 3; ++d) sigma[d] = sums.force_branch[d][d] / volume;
  const double p = (sigma[0] + sigma[1] + sigma[2]) / 3.0;
  if (axial_strain(state) > settings_.settle_strain && settings_.lateral == "constant_p") {
    const double error = std::fabs(p - settings_.target_pressure) / settings_.target_pressure;
    quality_.samples += 1.0;
    quality_.sum_squares += error * error;
    quality_.max_error = std::max(quality_.max_error, error);
  }
  const double lateral_target = settings_.lateral == "constant_p" ? 0.5 * (3.0 * settings_.target_pressure - sigma[2])
                                                                 : settings_.lateral_stress;
  // Each lateral axis: feed-forward of the volume-preserving rate −ε̇_z/2, plus a proportional and
  // an integral term on its stress error. The proportional gain is that of the isotropic servo
  // (1/(K τ)); the integral term learns the extra rate dilatancy or contraction needs, so that a
  // steady shear leaves no steady stress error.
  const double stiffness = sums.stiffness_branch2 / (3.0 * volume);
  const double longest = std::max({box.length[0], box.length[1], box.length[2]});
  Vec3 rate{{-0.5 * axial_rate, -0.5 * axial_rate, axial_rate}};
  if (stiffness > 0.0) {
    physics::ServoParams servo;
    servo.target_stress = lateral_target;
    servo.relaxation = settings_.relaxation;
    const double tau = physics::servo_relaxation_time(servo, stiffness, 0.6, settings_.density, longest);
    // Once per stage, when the sample carries the load it is sheared at (p within half of p'; a
    // loose start would give a long τ): the command steps stay regular from then on, and a
    // restart takes the interval from its checkpoint. The largest over the ranks, so that every
    // rank commands (and reduces) at the same steps whatever the bits of its sums.
    if (!interval_fixed_ && std::fabs(p - settings_.target_pressure) < 0.5 * settings_.target_pressure) {
      const double steps = std::floor(tau / (settings_.commands_per_relaxation * state.timestep));
      interval_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(max_over_ranks(state.comm, steps)));
      interval_fixed_ = true;
    }
    const double interval = interval_ * state.timestep;
    const double cap = 10.0 * settings_.axial_strain_rate + 0.1 * settings_.target_pressure / (stiffness * tau);
    for (int d = 0; d < 2; ++d) {
      const double proportional = (sigma[d] - lateral_target) / (stiffness * tau);
      integral_rate_[d] = std::clamp(integral_rate_[d] + proportional * interval / tau, -cap, cap);
      rate[d] = std::clamp(rate[d] + proportional + integral_rate_[d], -cap, cap);
    }
  }
  box.strain_rate = rate;
}

void TriaxialLoading::resume(SimulationState& state) {
  start_ = std::chrono::steady_clock::now();
  // Checkpoints written before the measured d was saved: measured again, on the resumed state.
  if (settings_.diameter_at_start && diameter_ <= 0.0) diameter_ = settings_.diameter_at_start(state);
  if (settings_.diameter_at_start) start_from_diameter(diameter_);
}

void TriaxialLoading::save_state(std::map<std::string, double>& out) const {
  out["triaxial.reference_z"] = reference_z_;
  if (settings_.diameter_at_start) out["triaxial.diameter_at_start"] = diameter_;
  out["triaxial.integral_x"] = integral_rate_[0];
  out["triaxial.integral_y"] = integral_rate_[1];
  out["triaxial.quality_samples"] = quality_.samples;
  out["triaxial.quality_sum_squares"] = quality_.sum_squares;
  out["triaxial.quality_max"] = quality_.max_error;
  out["triaxial.control_interval"] = static_cast<double>(interval_);
  out["triaxial.control_interval_fixed"] = interval_fixed_ ? 1.0 : 0.0;
}

void TriaxialLoading::restore_state(const std::map<std::string, double>& in) {
  reference_z_ = in.at("triaxial.reference_z");
  // The d measured at the stage's start, not again on the resumed state (d̄ moves with the
  // shear); resume() turns it into the rate with the deck's inertial number.
  const auto d = in.find("triaxial.diameter_at_start");
  diameter_ = d != in.end() ? d->second : 0.0;
  integral_rate_[0] = in.at("triaxial.integral_x");
  integral_rate_[1] = in.at("triaxial.integral_y");
  quality_.samples = in.at("triaxial.quality_samples");
  quality_.sum_squares = in.at("triaxial.quality_sum_squares");
  quality_.max_error = in.at("triaxial.quality_max");
  // An interval the deck sets applies from the restart on; otherwise the checkpoint's continues
  // (checkpoints written before the automatic interval commanded every 10 steps).
  const auto interval = in.find("triaxial.control_interval");
  const auto fixed = in.find("triaxial.control_interval_fixed");
  if (settings_.control_interval > 0) {
    interval_ = settings_.control_interval;
    interval_fixed_ = true;
  } else {
    interval_ = interval == in.end() ? 10 : static_cast<std::int64_t>(interval->second);
    interval_fixed_ = interval == in.end() || fixed == in.end() || fixed->second != 0.0;
  }
}

StepReads TriaxialLoading::reads_of_step(const SimulationState& state) const {
  // The box of the step is final here, so the strain the stop tests is known: the step that
  // reaches the target strain is the stage's last, which the driver measures. (A stop for the
  // wall-time budget writes a checkpoint only, which reads no per-contact force.)
  if (axial_strain(state) >= settings_.target_axial_strain) return StepReads{};
  const bool command = (state.step + 1) % interval_ == 0 && settings_.lateral != "constant_volume";
  return StepReads{command, false};
}

void TriaxialLoading::end_of_step(SimulationState& state) {
  if (state.step % interval_ != 0) return;
  FencedClock clock;
  control(state);
  command_seconds_ += clock.lap();
}

bool TriaxialLoading::stop_requested(const SimulationState& state) const {
  // The wall clock is read on command steps only, and the ranks agree on it (each one's clock
  // started at its own set-up): a rank that stopped alone would leave the others waiting.
  if (settings_.wall_seconds > 0.0 && state.step % interval_ == 0) {
    const bool over =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count() > settings_.wall_seconds;
    if (any_rank(state.comm, over)) {
      out_of_time_ = true;
      return true;
    }
  }
  return axial_strain(state) >= settings_.target_axial_strain;
}

}  // namespace polydem::app
