#pragma once
//! The time-step loop. It reads like the algorithm; everything else plugs in as a StepModule
//! (neighbor search, contact forces, servos, outputs) without editing the loop.
#include <mpi.h>

#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/box.hpp"
#include "core/integrator.hpp"
#include "core/particles.hpp"

namespace polydem::app {

struct SimulationState {
  Particles particles;  //!< this rank's owned particles (and its ghosts, see comm/ghost_exchange.hpp)
  PeriodicBox box;
  double timestep = 0.0;
  std::int64_t step = 0;
  double time = 0.0;
  //! For pre_force in a step: how far any owned particle drifted in it at most (dt max|v|,
  //! before the affine remap); infinite everywhere else (unknown).
  double step_drift = std::numeric_limits<double>::infinity();
  //! The ranks that share this simulation (global measures are summed over them);
  //! MPI_COMM_NULL: this process alone.
  MPI_Comm comm = MPI_COMM_NULL;
  //! For compute_forces: whether the per-contact forces of this pass must be kept for the stress
  //! sums (physics::contact_sums). False only in a step whose modules all said they do not read
  //! them (StepModule::reads_of_step); a contact pass may then skip storing them.
  bool keep_contact_forces = true;
};

//! What the end of a step reads: lets the loop leave out work whose result nobody reads.
struct StepReads {
  bool contact_forces = true;  //!< the per-contact forces of the step (stress sums, servos)
  bool velocities = true;      //!< the velocities at the end of the step (after the final kick)
};

//! Which force evaluation this is: the set-up pass before a run recomputes forces for the current
//! state without advancing any history (so a run split in two equals one run); a step pass does.
enum class ForcePass { setup, step };

//! A piece of the step. Every hook is optional; they are called in the order modules were added.
class StepModule {
 public:
  virtual ~StepModule() = default;
  virtual std::string name() const = 0;
  virtual void setup(SimulationState&) {}            //!< before the first step of a run (forces valid after)
  //! After the set-up force pass: what needs the current forces to start (a servo's first
  //! command), so that it sees the same forces whether the run goes on from an earlier stage or
  //! from a checkpoint (which holds particle forces but no per-contact ones).
  virtual void after_setup(SimulationState&) {}
  virtual void pre_force(SimulationState&) {}        //!< after the drift: exchange, neighbor rebuild
  virtual void compute_forces(SimulationState&, ForcePass) {}  //!< accumulate force and torque
  virtual void end_of_step(SimulationState&) {}      //!< after the final kick: servos, diagnostics, output
  virtual bool stop_requested(const SimulationState&) const { return false; }
  //! What this module's end_of_step of the step being taken (state.step + 1), and the driver
  //! after a stop this module requests after it, read of that step. Asked after pre_force, when
  //! the step's box and positions are final. The default, everything, is always right; a module
  //! that says less lets the loop skip storing per-contact forces and fold the final half kick
  //! into the next step's first sweep (the same operations, so the same bits either way).
  virtual StepReads reads_of_step(const SimulationState&) const { return StepReads{}; }
  //! Continuing from a checkpoint: like setup() but without touching any state the checkpoint
  //! restored (no force pass happens either, so the run continues bitwise).
  virtual void resume(SimulationState&) {}
  //! Module state a checkpoint must carry (servo integrators, reference lengths), by name.
  virtual void save_state(std::map<std::string, double>&) const {}
  virtual void restore_state(const std::map<std::string, double>&) {}
};

class Simulation {
 public:
  Simulation(SimulationState state, IntegratorSettings integrator);

  SimulationState& state() { return state_; }
  const SimulationState& state() const { return state_; }
  //! Modules are shared: those with state that outlives a stage (contacts and their history)
  //! are kept by the driver across stages.
  void add_module(std::shared_ptr<StepModule> module);
  void clear_modules() { modules_.clear(); }

  //! Forces for the current positions (called once before a run so that the first kick is right).
  void setup();
  //! Before continuing a checkpointed run: modules' resume() only; forces come from the checkpoint.
  void resume();
  //! Advance `steps` steps (fewer if a module asks to stop); returns the steps taken. On return
  //! the velocities are complete (the last final kick is taken), and the per-contact forces are
  //! kept when the run took all its steps or a module said it reads the last one (a stop for a
  //! signal or the wall-time budget may leave them out; contact sums then refuse to run).
  std::int64_t run(std::int64_t steps);

 private:
  void compute_forces(ForcePass pass);
  //! What the modules read of the step being taken; everything on the last step of a run.
  StepReads reads_of_step(bool last_of_run) const;

  SimulationState state_;
  VelocityVerlet integrator_;
  std::vector<std::shared_ptr<StepModule>> modules_;
};

}  // namespace polydem::app
