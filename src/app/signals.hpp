#pragma once
//! SIGTERM and SIGINT as a request to stop: the handler only sets a flag (all a signal handler
//! may safely do); the run loop polls it between steps, writes a checkpoint and exits cleanly.
//! A batch system's SIGTERM before the wall-time limit then costs no work.
#include <mpi.h>

#include <string>

#include "run/simulation.hpp"

namespace polydem::app {

//! Installs the handlers for SIGTERM and SIGINT (idempotent). A second signal of either kind
//! while a stop is pending restores the default action and re-raises it, so an impatient
//! Ctrl-C still ends the process.
void install_stop_signal_handlers();
//! Whether a SIGTERM or SIGINT arrived since installation (or the last clear_stop_request).
bool stop_requested();
//! The signal that asked to stop (SIGTERM or SIGINT), 0 when none did.
int stop_signal();
//! "SIGTERM", "SIGINT" or "" (for messages): of this rank's signal.
std::string stop_signal_name();
//! The name of signal number `signal`: "SIGTERM", "SIGINT" or "".
std::string signal_name(int signal);
//! Forgets a pending request (tests; a driver that handled it and goes on).
void clear_stop_request();
//! Whether any rank of `comm` got a stop request (collective: every rank stops at the same step,
//! since a signal may reach only some of them).
bool stop_requested_on_any_rank(MPI_Comm comm);
//! The signal that asked any rank of `comm` to stop (the larger number where ranks got different
//! ones), 0 when none did; collective. What rank 0 reports when the signal reached another rank.
int stop_signal_on_any_rank(MPI_Comm comm);

//! Ends Simulation::run before the next step once a stop was requested on any rank of `comm`.
class StopOnSignal : public StepModule {
 public:
  explicit StopOnSignal(MPI_Comm comm = MPI_COMM_WORLD) : comm_(comm) {}
  std::string name() const override { return "stop_on_signal"; }
  bool stop_requested(const SimulationState&) const override { return stop_requested_on_any_rank(comm_); }
  //! After a stop the driver writes a checkpoint (no per-contact force), and the loop completes
  //! the last step's velocities before it returns.
  StepReads reads_of_step(const SimulationState&) const override { return StepReads{false, false}; }

 private:
  MPI_Comm comm_;
};

}  // namespace polydem::app
