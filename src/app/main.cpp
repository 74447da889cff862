// polydem executable: parse the command line and the input deck, then hand over to the driver.
#include <Kokkos_Core.hpp>
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "analysis/progress.hpp"
#include "app/cli.hpp"
#include "app/config.hpp"
#include "app/driver.hpp"
#include "app/exit_status.hpp"
#include "app/input_reader.hpp"
#include "app/version.hpp"
#include "core/types.hpp"
#include "io/atomic_file.hpp"

namespace {

//! Kokkos 3.4 takes --kokkos-threads; 3.7 and later --kokkos-num-threads.
std::string kokkos_threads_flag(int threads) {
#if KOKKOS_VERSION >= 30700
  return "--kokkos-num-threads=" + std::to_string(threads);
#else
  return "--kokkos-threads=" + std::to_string(threads);
#endif
}

//! Whether every rank of `errors` (a communicator for this alone) arrives here within `seconds`:
//! an error raised on every rank alike (a check, a refused checkpoint, a safety stop: each decided
//! by a collective, so the ranks get there together) rather than on some ranks, while the others
//! wait in a collective that will never complete.
bool every_rank_failed(MPI_Comm errors, double seconds) {
  MPI_Request request;
  MPI_Ibarrier(errors, &request);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (;;) {
    int done = 0;
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;  // the request is left: MPI_Abort follows
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

}  // namespace

int main(int argc, char** argv) {
  using polydem::app::ExitStatus;
  using polydem::app::code;
  int exit_code = 0;
  auto options = polydem::app::parse_command_line(argc, argv, exit_code);
  if (!options) return exit_code;
  // Before MPI_Init every rank of a launch reads the deck alike: the first one reports.
  const bool reports = polydem::app::launcher_rank() == 0;

  // The whole input is validated before MPI, Kokkos or any output file is touched.
  polydem::app::RunConfig config;
  try {
    auto document = polydem::app::InputDocument::parse_file(options->input);
    for (const auto& assignment : options->overrides) document.apply_override(assignment);
    config = polydem::app::read_config(document);
  } catch (const std::exception& e) {
    if (reports) std::fprintf(stderr, "polydem: input error: %s\n", e.what());
    return code(ExitStatus::input);
  }
  // Kokkos warns when OMP_PROC_BIND is unset; without a binding request, leave threads unbound.
  setenv("OMP_PROC_BIND", "false", 0);
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  MPI_Comm errors = MPI_COMM_NULL;  // for every_rank_failed(): apart from the run's messages
  MPI_Comm_dup(MPI_COMM_WORLD, &errors);
  // One screen: rank 0 reports; the others keep stderr for their own errors.
  if (rank != 0 && !std::freopen("/dev/null", "w", stdout)) return 1;
  std::vector<std::string> kokkos_args{argv[0]};
  if (options->threads > 0) kokkos_args.push_back(kokkos_threads_flag(options->threads));
  std::vector<char*> kokkos_argv;
  for (auto& a : kokkos_args) kokkos_argv.push_back(a.data());
  int kokkos_argc = static_cast<int>(kokkos_argv.size());
  Kokkos::initialize(kokkos_argc, kokkos_argv.data());
  int status = code(ExitStatus::success);
  bool failed = false;
  std::string why;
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
    else
      status = code(summary.out_of_time ? ExitStatus::wall_time : ExitStatus::stopped_by_signal);
  } catch (const std::exception& e) {
    failed = true;
    why = e.what();
    status = code(polydem::app::exit_status_of(e));
  }
  if (failed) {
    polydem::app::clear_progress_line();  // a progress line the error would otherwise continue
    std::fflush(stdout);
    // One message: rank 0's when every rank failed alike, else each failing rank's own (with its
    // number); the ranks still waiting for a failed one are ended by MPI_Abort.
    if (ranks == 1 || every_rank_failed(errors, 2.0)) {
      MPI_Bcast(&status, 1, MPI_INT, 0, errors);
      if (rank == 0) std::fprintf(stderr, "polydem: error: %s\n", why.c_str());
      // A failed parallel HDF5 file cannot be closed, and MPI_Finalize would crash in HDF5's
      // clean-up of it: end here, with the status.
      if (ranks > 1 && polydem::app::parallel_hdf5_file_left_open()) {
        std::fflush(stderr);
        MPI_Abort(MPI_COMM_WORLD, status);
      }
    } else {
      std::fprintf(stderr, "polydem: error on rank %d of %d: %s\n", rank, ranks, why.c_str());
      std::fflush(stderr);
      MPI_Abort(MPI_COMM_WORLD, status);
    }
  }
  MPI_Comm_free(&errors);
  Kokkos::finalize();
  MPI_Finalize();
  return status;
}
