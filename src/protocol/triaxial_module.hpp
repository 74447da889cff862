#pragma once
//! Triaxial loading of the periodic cell (the experiment of the paper): the axial direction z is
//! strain-controlled at a constant rate; the lateral directions x and y follow one of
//!   - "constant_p": stress-controlled so that the mean stress stays at p_target (the paper's test:
//!     lateral target (3 p_target − σ_zz)/2, so the inertial number stays constant);
//!   - "constant_lateral": stress-controlled at a fixed σ_xx = σ_yy (conventional drained test);
//!   - "constant_volume": strain-controlled at ε̇_x = ε̇_y = −ε̇_z/2 (undrained-like).
//! Stress control on each lateral axis: the volume-preserving rate −ε̇_z/2 as feed-forward, plus
//! proportional and integral terms on the axis's stress error, with the gain of the isotropic law
//! of physics/stress_servo.hpp (1/(K τ), K the affine stiffness, τ a few wave crossings). The module
//! reports the servo quality (rms and max of |p − p_target|/p_target after the first 0.1 % of
//! axial strain) and ends its stage at a target axial strain or a wall-clock budget.
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "run/contact_module.hpp"
#include "analysis/diagnostics.hpp"
#include "physics/stress_servo.hpp"

namespace polydem::app {

struct TriaxialSettings {
  std::string lateral = "constant_p";  //!< constant_p | constant_lateral | constant_volume
  double axial_strain_rate = 0.0;      //!< ε̇1 > 0: compression along z (1/s)
  //! When set, ε̇1 = axial_strain_rate_for(d) with d measured on the state at the stage's start
  //! (d̄, which needs the contacts), at set-up. A resumed stage takes the d its checkpoint saved,
  //! not one measured on the sheared state.
  std::function<double(const SimulationState&)> diameter_at_start;
  std::function<double(double)> axial_strain_rate_for;
  double target_pressure = 1e5;        //!< p' for constant_p; also the stress scale of the servo
  double lateral_stress = 1e5;         //!< σ3 for constant_lateral
  double target_axial_strain = 0.02;   //!< stop at ε1 (compression positive)
  double wall_seconds = 0.0;           //!< stop after this much wall time (0: no limit)
  double relaxation = 1.0;             //!< servo time constant, in stress-wave crossing times
  //! Steps between servo commands; 0: automatic, τ / commands_per_relaxation (at least 1), fixed at
  //! the stage's first command with contacts and p within half of p_target (every 10 steps until
  //! then).
  std::int64_t control_interval = 0;
  //! Commands per servo time constant τ in automatic mode: the PI law acts on a time scale of τ
  //! (a wave crossing), so 50 commands per τ follow it closely while the stress is measured on a
  //! small share of the steps (measured: perf/RESULTS.md, "Triaxial stage").
  double commands_per_relaxation = 50.0;
  double density = 0.0;
  double settle_strain = 1e-3;         //!< servo statistics start after this axial strain
};

struct ServoQuality {
  double samples = 0.0, sum_squares = 0.0, max_error = 0.0;
  double rms() const { return samples > 0 ? std::sqrt(sum_squares / samples) : 0.0; }
};

class TriaxialLoading : public StepModule {
 public:
  TriaxialLoading(const TriaxialSettings& settings, std::shared_ptr<const ContactModule> contacts);
  std::string name() const override { return "triaxial"; }
  void setup(SimulationState& state) override;
  void after_setup(SimulationState& state) override;
  void end_of_step(SimulationState& state) override;
  bool stop_requested(const SimulationState& state) const override;
  StepReads reads_of_step(const SimulationState& state) const override;
  void resume(SimulationState& state) override;
  void save_state(std::map<std::string, double>& out) const override;
  void restore_state(const std::map<std::string, double>& in) override;

  const ServoQuality& quality() const { return quality_; }
  double axial_strain(const SimulationState& state) const { return -std::log(state.box.length[2] / reference_z_); }
  bool out_of_time() const { return out_of_time_; }
  double axial_strain_rate() const { return settings_.axial_strain_rate; }
  //! Steps between servo commands in use (automatic: 10 until the first command with contacts).
  std::int64_t control_interval() const { return interval_; }
  //! Wall seconds spent in the servo's commands so far (stress sums, their reduction over the
  //! ranks, the control law): the servo's share of a step, reported in the stage's time split.
  double command_seconds() const { return command_seconds_; }

 private:
  void control(SimulationState& state);

  TriaxialSettings settings_;
  std::shared_ptr<const ContactModule> contacts_;
  double reference_z_ = 1.0;
  ServoQuality quality_;
  double command_seconds_ = 0.0;
  std::int64_t interval_ = 10;
  bool interval_fixed_ = false;
  void start_from_diameter(double d);
  double diameter_ = 0.0;  //!< the measured d at the stage's start (diameter_at_start set)
  double integral_rate_[2] = {0.0, 0.0};  //!< the servo's integral term per lateral axis (1/s)
  std::chrono::steady_clock::time_point start_;
  mutable bool out_of_time_ = false;
};

}  // namespace polydem::app
