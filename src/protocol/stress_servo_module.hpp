#pragma once
//! The isotropic stress servo as a step module: every few steps it measures the mean stress and
//! the affine stiffness and sets the three box strain rates by the control law of
//! physics/stress_servo.hpp; it ends its stage once the sample is at the target stress and in
//! equilibrium (stress, unbalanced-force and kinetic-energy criteria all met at once).
#include <cstdint>
#include <memory>

#include "run/contact_module.hpp"
#include "analysis/diagnostics.hpp"
#include "physics/stress_servo.hpp"

namespace polydem::app {

struct EquilibriumCriteria {
  double stress_tolerance = 0.01;   //!< |p − p_target| / p_target
  double unbalanced_force = 0.01;   //!< mean |F_net| / mean contact force
  double kinetic_energy = 1e-4;     //!< E_kin / (p_target V): loose; rattlers keep moving between contacts
};

struct IsotropicServoSettings {
  physics::ServoParams servo;
  EquilibriumCriteria criteria;
  std::int64_t control_interval = 10;  //!< steps between strain-rate updates
  std::int64_t check_interval = 200;   //!< steps between equilibrium checks
  double density = 0.0;
  SizeStatistics sizes;
};

class IsotropicServo : public StepModule {
 public:
  IsotropicServo(const IsotropicServoSettings& settings, std::shared_ptr<const ContactModule> contacts);
  std::string name() const override { return "isotropic_servo"; }
  void setup(SimulationState& state) override;
  void after_setup(SimulationState& state) override;
  void end_of_step(SimulationState& state) override;
  bool stop_requested(const SimulationState&) const override { return converged_; }
  StepReads reads_of_step(const SimulationState& state) const override;
  void save_state(std::map<std::string, double>& out) const override {
    out["servo.solid_fraction"] = last_.solid_fraction;
  }
  void restore_state(const std::map<std::string, double>& in) override {
    last_.solid_fraction = in.at("servo.solid_fraction");
  }

  bool converged() const { return converged_; }
  //! The last equilibrium check (for the stage summary).
  const Diagnostics& last_check() const { return last_; }
  //! Wall seconds spent in commands and equilibrium checks so far.
  double command_seconds() const { return command_seconds_; }

 private:
  void control(SimulationState& state);
  bool in_equilibrium(const SimulationState& state);

  IsotropicServoSettings settings_;
  std::shared_ptr<const ContactModule> contacts_;
  bool converged_ = false;
  Diagnostics last_;
  double command_seconds_ = 0.0;
};

}  // namespace polydem::app
