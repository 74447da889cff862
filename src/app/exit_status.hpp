#pragma once
//! The exit statuses of polydem, one per way a run ends (README, "Exit status"): stable values that
//! job scripts may test. main() maps the exceptions that end a run to them (exit_status_of).
#include <exception>
#include <stdexcept>

namespace polydem::app {

enum class ExitStatus : int {
  //! All stages done and final.data written; also --check on a valid deck, --help, --version.
  success = 0,
  //! A failure while running: an output could not be written, an MPI or internal error. What was
  //! written before stays (checkpoints, the time series up to the failure).
  failure = 1,
  //! The command line or the input deck was refused (unknown option or key, wrong type, value out
  //! of range, a --set that does not parse, a [domain] grid that does not fit the rank count).
  //! Nothing was written.
  input = 2,
  //! A data file was refused or the sample could not be made: [sample] file (LAMMPS data), the
  //! checkpoint of --restart, a random cloud that cannot be placed. Nothing was written.
  data = 3,
  //! Safety stop: an overlap above [run] max_overlap or a non-finite state. The state at the stop
  //! is in final.data.
  safety_stop = 4,
  //! Stopped by SIGTERM or SIGINT: a checkpoint was written; --restart continues the run.
  stopped_by_signal = 5,
  //! A triaxial stage's wall_time budget was used up: a checkpoint was written; --restart
  //! continues the run (the planned end of one chunk of a long run: a job script resubmits on 6).
  wall_time = 6,
};

constexpr int code(ExitStatus s) { return static_cast<int>(s); }

//! A data file or generated sample refused (ExitStatus::data): thrown where the run reads its
//! sample or checkpoint.
struct DataError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

//! The status for an exception that ended the run: std::invalid_argument (and the deck's
//! InputError) input, DataError data, SafetyStop safety_stop, anything else failure.
ExitStatus exit_status_of(const std::exception& e);

//! The status for a command-line parse error of CLI11 (its exit code): 0 stays 0 (--help,
//! --version), anything else is ExitStatus::input.
ExitStatus exit_status_of_cli(int cli11_exit_code);

}  // namespace polydem::app
