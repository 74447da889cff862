#pragma once
//! Command line: polydem INPUT.toml [--set key=value ...] [--threads N] [--check] [--restart DIR_OR_FILE]
//! [--overwrite] [--help] [--version]
#include <optional>
#include <string>
#include <vector>

namespace polydem::app {

struct CliOptions {
  std::string input;
  std::vector<std::string> overrides;  //!< --set key=value, applied in order
  int threads = 0;                     //!< 0: Kokkos default (OMP_NUM_THREADS or all cores)
  bool check_only = false;             //!< validate the input and stop
  std::string restart;                 //!< checkpoint file or output directory to continue from
  bool overwrite = false;              //!< a fresh run may remove an earlier run's outputs first
};

//! Parses argv. Returns nullopt when the program should exit with `exit_code` (help, version: 0;
//! a usage error: ExitStatus::input, app/exit_status.hpp; the message has been printed).
std::optional<CliOptions> parse_command_line(int argc, char** argv, int& exit_code);

//! This process's rank as its launcher (mpirun, srun with PMI) set it in the environment, known
//! before MPI_Init; 0 when not launched so. Messages before MPI_Init come from rank 0 only.
int launcher_rank();

}  // namespace polydem::app
