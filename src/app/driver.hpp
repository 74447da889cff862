#pragma once
//! The run driver: from a validated RunConfig to a finished run (sample, stages, outputs).
#include "app/config.hpp"

namespace polydem::app {

struct RunSummary {
  std::string output_directory;
  std::int64_t steps = 0;
  double timestep = 0.0;
};

//! Everything that can fail on bad input fails before the output directory is touched.
RunSummary run_simulation(const RunConfig& config);

}  // namespace polydem::app
