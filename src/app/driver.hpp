#pragma once
//! The run driver: from a validated RunConfig to a finished run (sample, stages, outputs).
#include <string>

#include "app/config.hpp"

namespace polydem::app {

struct RunSummary {
  std::string output_directory;
  std::int64_t steps = 0;
  double timestep = 0.0;
  bool stopped_early = false;  //!< by a signal or a wall-time budget, after writing a checkpoint
  bool out_of_time = false;    //!< stopped_early by a triaxial stage's wall-time budget (else by a signal)
};

//! Everything that can fail on bad input fails before the output directory is touched: a deck
//! problem as std::invalid_argument, a refused data file, sample or checkpoint as DataError
//! (app/exit_status.hpp), a safety stop as SafetyStop.
//! `restart`: a checkpoint file or an output directory (its newest checkpoint), or empty.
//! `overwrite`: a fresh run into a directory holding polydem outputs removes them (else refused).
RunSummary run_simulation(const RunConfig& config, const std::string& restart = "", bool overwrite = false);

//! The run's first phase alone (`--check`): every check that run_simulation() makes before it
//! writes anything (the sample generated or read, or the checkpoint read and compared with the
//! deck, for this rank count), and nothing written. Throws what run_simulation() would.
void check_simulation(const RunConfig& config, const std::string& restart = "", bool overwrite = false);

}  // namespace polydem::app
