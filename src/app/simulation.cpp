#include "app/simulation.hpp"

namespace polydem::app {

Simulation::Simulation(SimulationState state, IntegratorSettings integrator)
    : state_(std::move(state)), integrator_(integrator) {}

void Simulation::add_module(std::shared_ptr<StepModule> module) { modules_.push_back(std::move(module)); }

void Simulation::compute_forces(ForcePass pass) {
  // In a step the first sweep (initial_integrate) has cleared the owned particles' forces.
  if (pass == ForcePass::step)
    state_.particles.zero_ghost_forces();
  else
    state_.particles.zero_forces();
  for (auto& m : modules_) m->compute_forces(state_, pass);
}

void Simulation::setup() {
  state_.step_drift = std::numeric_limits<double>::infinity();
  for (auto& m : modules_) m->setup(state_);
  for (auto& m : modules_) m->pre_force(state_);
  compute_forces(ForcePass::setup);
  for (auto& m : modules_) m->after_setup(state_);
}

void Simulation::resume() {
  for (auto& m : modules_) m->resume(state_);
}

std::int64_t Simulation::run(std::int64_t steps) {
  Particles& particles = state_.particles;
  const double dt = state_.timestep;
  std::int64_t taken = 0;
  for (; taken < steps; ++taken) {
    for (auto& m : modules_)
      if (m->stop_requested(state_)) return taken;

    const PeriodicBox next = deformed(state_.box, dt);      // box strain at the current rates
    // half kick, drift, affine remap of the positions into the deformed box: one sweep
    const double speed = integrator_.initial_integrate(particles, dt, AffineRemap(state_.box, next));
    state_.box = next;
    state_.step_drift = dt * speed;
    for (auto& m : modules_) m->pre_force(state_);         // exchange, neighbor rebuild if needed
    state_.step_drift = std::numeric_limits<double>::infinity();
    compute_forces(ForcePass::step);                        // contact forces and torques
    integrator_.final_integrate(particles, dt);            // second half kick
    state_.step += 1;
    state_.time += dt;
    for (auto& m : modules_) m->end_of_step(state_);       // servos, diagnostics, output
  }
  return taken;
}

}  // namespace polydem::app
