#include "run/simulation.hpp"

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

StepReads Simulation::reads_of_step(bool last_of_run) const {
  StepReads reads{false, false};
  if (last_of_run) return StepReads{};  // the caller reads the state the run ends in
  for (const auto& m : modules_) {
    const StepReads r = m->reads_of_step(state_);
    reads.contact_forces = reads.contact_forces || r.contact_forces;
    reads.velocities = reads.velocities || r.velocities;
  }
  return reads;
}

std::int64_t Simulation::run(std::int64_t steps) {
  Particles& particles = state_.particles;
  const double dt = state_.timestep;
  std::int64_t taken = 0;
  bool kick_pending = false;  // the last step's final half kick, left for the next first sweep
  for (; taken < steps; ++taken) {
    bool stop = false;
    // Every module is asked, even after one said stop: some answer collectively over the ranks.
    for (auto& m : modules_) stop = m->stop_requested(state_) || stop;
    if (stop) break;

    const PeriodicBox next = deformed(state_.box, dt);      // box strain at the current rates
    // (the last step's second half kick, if left), half kick, drift, affine remap of the
    // positions into the deformed box: one sweep
    const double speed = integrator_.initial_integrate(particles, dt, AffineRemap(state_.box, next), kick_pending);
    state_.box = next;
    state_.step_drift = dt * speed;
    for (auto& m : modules_) m->pre_force(state_);         // exchange, neighbor rebuild if needed
    state_.step_drift = std::numeric_limits<double>::infinity();
    const StepReads reads = reads_of_step(taken + 1 == steps);
    state_.keep_contact_forces = reads.contact_forces;
    compute_forces(ForcePass::step);                        // contact forces and torques
    state_.keep_contact_forces = true;
    kick_pending = !reads.velocities;
    if (!kick_pending) integrator_.final_integrate(particles, dt);  // second half kick
    state_.step += 1;
    state_.time += dt;
    for (auto& m : modules_) m->end_of_step(state_);       // servos, diagnostics, output
  }
  if (kick_pending) integrator_.final_integrate(particles, dt);  // a stop: the state is complete
  return taken;
}

}  // namespace polydem::app
