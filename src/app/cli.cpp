#include "app/cli.hpp"

#include <CLI/CLI.hpp>

#include <cstdlib>
#include <iostream>
#include <sstream>

#include "app/exit_status.hpp"
#include "app/version.hpp"

namespace polydem::app {

std::optional<CliOptions> parse_command_line(int argc, char** argv, int& exit_code) {
  CliOptions options;
  CLI::App cli{"polydem: discrete element method for highly polydisperse granular media"};
  cli.set_version_flag("--version", std::string("polydem ") + POLYDEM_VERSION);
  cli.add_option("input", options.input, "TOML input deck")->required()->check(CLI::ExistingFile);
  cli.add_option("--set", options.overrides,
                 "override an input key, e.g. --set sample.particles=500 --set stage.2.steps=100")
      ->take_all()->allow_extra_args(false);
  cli.add_option("--threads", options.threads, "host threads (OpenMP backend)")->check(CLI::Range(1, 4096));
  cli.add_flag("--check", options.check_only,
               "run every check of the start (deck, run directory, sample or checkpoint, box, decomposition for "
               "this rank count, time step, overlaps) without writing anything, and exit");
  cli.add_flag("--overwrite", options.overwrite,
               "a fresh run into a directory holding an earlier run's outputs: remove them first (polydem's "
               "outputs only)");
  cli.add_option("--restart", options.restart,
                 "continue from a checkpoint file, or from the newest checkpoint in an output directory")
      ->check(CLI::ExistingPath);
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11's own codes (105, 106, 109, ...) become ExitStatus::input; --help and --version 0. Under
    // a launcher every rank parses alike: the first one prints.
    std::ostringstream discard;
    const int cli11_code = launcher_rank() == 0 ? cli.exit(e) : cli.exit(e, discard, discard);
    exit_code = code(exit_status_of_cli(cli11_code));
    return std::nullopt;
  }
  return options;
}

int launcher_rank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_RANK"})
    if (const char* value = std::getenv(name)) return std::atoi(value);
  return 0;
}

}  // namespace polydem::app
