// polydem executable: parse the command line and the input deck, then hand over to the driver.
#include <Kokkos_Core.hpp>
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/cli.hpp"
#include "app/config.hpp"
#include "app/driver.hpp"
#include "app/input_reader.hpp"
#include "app/version.hpp"
#include "core/types.hpp"

namespace {

//! Kokkos 3.4 takes --kokkos-threads; 3.7 and later --kokkos-num-threads.
std::string kokkos_threads_flag(int threads) {
#if KOKKOS_VERSION >= 30700
  return "--kokkos-num-threads=" + std::to_string(threads);
#else
  return "--kokkos-threads=" + std::to_string(threads);
#endif
}

}  // namespace

int main(int argc, char** argv) {
  int exit_code = 0;
  auto options = polydem::app::parse_command_line(argc, argv, exit_code);
  if (!options) return exit_code;

  // The whole input is validated before MPI, Kokkos or any output file is touched.
  polydem::app::RunConfig config;
  try {
    auto document = polydem::app::InputDocument::parse_file(options->input);
    for (const auto& assignment : options->overrides) document.apply_override(assignment);
    config = polydem::app::read_config(document);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "polydem: input error: %s\n", e.what());
    return 2;
  }
  // Kokkos warns when OMP_PROC_BIND is unset; without a binding request, leave threads unbound.
  setenv("OMP_PROC_BIND", "false", 0);
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  // One screen: rank 0 reports; the others keep stderr for their own errors.
  if (rank != 0 && !std::freopen("/dev/null", "w", stdout)) return 1;
  std::vector<std::string> kokkos_args{argv[0]};
  if (options->threads > 0) kokkos_args.push_back(kokkos_threads_flag(options->threads));
  std::vector<char*> kokkos_argv;
  for (auto& a : kokkos_args) kokkos_argv.push_back(a.data());
  int kokkos_argc = static_cast<int>(kokkos_argv.size());
  Kokkos::initialize(kokkos_argc, kokkos_argv.data());
  int status = 0;
  try {
    std::printf("polydem %s, Kokkos execution space %s\n", POLYDEM_VERSION,
                polydem::ExecSpace::name());
    if (options->check_only) {  // the run's own checks, for this rank count; nothing written
      polydem::app::check_simulation(config, options->restart, options->overwrite);
      std::printf("%s: input is valid\n", options->input.c_str());
    } else if (const auto summary = polydem::app::run_simulation(config, options->restart, options->overwrite);
               !summary.stopped_early)
      std::printf("done: %lld steps, dt = %.6e s; outputs in %s/ (initial.data, thermo.csv, final.data, "
                  "snapshots and checkpoints if asked)\n",
                  static_cast<long long>(summary.steps), summary.timestep, summary.output_directory.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "polydem: error: %s\n", e.what());
    status = 1;
    // Checks of input and decomposition fail on every rank alike; anything else may have
    // failed on one rank only, with the others waiting in a collective: end them all.
    if (ranks > 1) {
      std::fflush(stderr);
      MPI_Abort(MPI_COMM_WORLD, status);
    }
  }
  Kokkos::finalize();
  MPI_Finalize();
  return status;
}
