#include "app/driver.hpp"

#include <sys/resource.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/diagnostics.hpp"
#include "analysis/distributions.hpp"
#include "analysis/progress.hpp"
#include "analysis/thermo.hpp"
#include "app/deck_record.hpp"
#include "app/run_checks.hpp"
#include "app/run_directory.hpp"
#include "app/exit_status.hpp"
#include "app/signals.hpp"
#include "comm/distribute.hpp"
#include "core/fenced_clock.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint_distribute.hpp"
#include "io/checkpoint_restore.hpp"
#include "io/checkpoint_writer.hpp"
#include "io/dump_output.hpp"
#include "io/hdf5_snapshot.hpp"
#include "io/lammps_data.hpp"
#include "io/time_series_file.hpp"
#include "physics/hertz_mindlin.hpp"
#include "protocol/sample.hpp"
#include "protocol/stress_servo_module.hpp"
#include "protocol/triaxial_module.hpp"
#include "run/contact_module.hpp"
#include "run/rank_reduce.hpp"
#include "run/simulation.hpp"

namespace polydem::app {

// A run in five phases, each a function below, in the order run_simulation() calls them:
// 1. check the deck, the run directory, the sample or checkpoint (against the deck), the box, the
//    decomposition, the time step and the initial overlaps, and make the contact module (a
//    checkpoint's contacts restored): everything that can fail on input, before any output;
//    `--check` runs this phase alone (check_simulation);
// 2. prepare the state: output directory (--overwrite's clearing, run.toml), initial.data, the
//    particles dealt to the ranks;
// 3. assemble what outlives a stage: the writers;
// 4. run each stage: its loading module and outputs, the loop, its report;
// 5. finish: final.data, or the state at a safety stop.
namespace {

//! The time split of a stage, LAMMPS style: each phase's largest time over the ranks, with the
//! rest ("other": integration, servos, diagnostics, output) from the total. A fixed key=value
//! line that perf/step_bench.sh parses.
//! `servo`: seconds in the stage's servo commands (part of "other"), printed as servo=; < 0: no servo.
void print_time_split(double seconds, const PhaseTimes& before, const PhaseTimes& after, std::int64_t steps,
                      const SimulationState& state, double servo) {
  double phases[4] = {after.neighbor - before.neighbor, after.force - before.force, after.comm - before.comm, servo};
  long long particles = static_cast<long long>(state.particles.size());
  MPI_Allreduce(MPI_IN_PLACE, phases, 4, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &particles, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (steps <= 0 || seconds <= 0.0) return;
  const double other = std::max(0.0, seconds - phases[0] - phases[1] - phases[2]);
  const double rate = static_cast<double>(particles) * static_cast<double>(steps) / seconds;
  std::printf("  timing: seconds=%.6g steps=%lld particles=%lld particle_steps_per_second=%.6g neighbor=%.6g "
              "force=%.6g comm=%.6g other=%.6g (%.0f/%.0f/%.0f/%.0f %%)\n",
              seconds, static_cast<long long>(steps), particles, rate, phases[0], phases[1], phases[2], other,
              100 * phases[0] / seconds, 100 * phases[1] / seconds, 100 * phases[2] / seconds, 100 * other / seconds);
  if (servo >= 0.0)
    std::printf("  servo: servo=%.6g s in its commands (stress sums over the ranks, control law; a servo stage's "
                "equilibrium checks too), %.1f %% of the stage, within other\n",
                phases[3], 100 * phases[3] / seconds);
}

//! Where the stage's communication went (several ranks): the per-step forward and reverse
//! exchanges split into packing, MPI and unpacking (each the largest over the ranks, the MPI time
//! also the smallest: a rank ahead of its partner waits in MPI, so largest minus smallest bounds
//! the wait from below); the rest of the comm phase is the rebuilds' migration and borders.
//! Messages and bytes are per step and rank, averaged over the ranks; the force pass's largest
//! and smallest time over the ranks show the imbalance a rank waits for. A fixed key=value line.
void print_comm_split(const PhaseTimes& before, const PhaseTimes& after, const comm::ExchangeStats& from,
                      const comm::ExchangeStats& to, std::int64_t steps, int ranks) {
  if (ranks < 2 || steps <= 0) return;
  const double pack = to.pack_seconds - from.pack_seconds, transfer = to.transfer_seconds - from.transfer_seconds,
               unpack = to.unpack_seconds - from.unpack_seconds;
  double largest[4] = {pack, transfer, unpack, std::max(0.0, (after.comm - before.comm) - pack - transfer - unpack)};
  double smallest[2] = {transfer, after.force - before.force};
  double largest_force = smallest[1];
  double per_step[3] = {static_cast<double>(to.step_messages - from.step_messages),
                        static_cast<double>(to.step_bytes - from.step_bytes), static_cast<double>(to.ghosts)};
  MPI_Allreduce(MPI_IN_PLACE, largest, 4, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, smallest, 2, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &largest_force, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, per_step, 3, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  const double rank_steps = static_cast<double>(steps) * ranks;
  std::printf("  comm: pack=%.6g transfer=%.6g transfer_smallest_rank=%.6g unpack=%.6g rebuild_exchanges=%.6g "
              "messages_per_step=%.6g bytes_per_step=%.6g ghosts_per_rank=%.6g force_largest_rank=%.6g "
              "force_smallest_rank=%.6g (per rank; seconds of the stage, largest rank unless named)\n",
              largest[0], largest[1], smallest[0], largest[2], largest[3], per_step[0] / rank_steps,
              per_step[1] / rank_steps, per_step[2] / ranks, largest_force, smallest[1]);
}

//! The run's peak resident memory (getrusage: the high-water mark of the whole process, sample
//! generation, checkpoints and final.data included), the largest rank's and all ranks' together,
//! and per particle. A fixed key=value line that perf/ scripts parse.
void print_peak_memory(const SimulationState& state) {
  struct rusage usage {};
  getrusage(RUSAGE_SELF, &usage);
  double peak[2] = {static_cast<double>(usage.ru_maxrss) * 1024.0, 0.0};  // ru_maxrss: KiB on Linux
  peak[1] = peak[0];
  long long particles = static_cast<long long>(state.particles.size());
  MPI_Allreduce(MPI_IN_PLACE, &peak[0], 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &peak[1], 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &particles, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (particles <= 0) return;
  std::printf("  memory: peak_rank_bytes=%.6g peak_total_bytes=%.6g bytes_per_particle=%.6g (peak resident, "
              "largest rank / all ranks)\n",
              peak[0], peak[1], peak[1] / static_cast<double>(particles));
}

// --- 1. Check ------------------------------------------------------------------------------------

void broadcast_string(std::string& s) {
  int n = static_cast<int>(s.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
  s.resize(static_cast<std::size_t>(n));
  MPI_Bcast(s.data(), n, MPI_CHAR, 0, MPI_COMM_WORLD);
}

//! Runs `f` on rank 0 only; what it throws is thrown on every rank (std::invalid_argument as
//! such, anything else as std::runtime_error), so that no rank waits for one that failed.
template <class F>
void on_root(int rank, F&& f) {
  int kind = 0;
  std::string why;
  if (rank == 0) {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      kind = 1;
      why = e.what();
    } catch (const DataError& e) {
      kind = 3;
      why = e.what();
    } catch (const std::exception& e) {
      kind = 2;
      why = e.what();
    }
  }
  MPI_Bcast(&kind, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (kind == 0) return;
  broadcast_string(why);
  if (kind == 1) throw std::invalid_argument(why);
  if (kind == 3) throw DataError(why);
  throw std::runtime_error(why);
}

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

//! The deck's settings that depend on the rank count (the same check on every rank).
void check_deck_for_ranks(const RunConfig& config, int ranks) {
  if (ranks > 1) {
    const std::string on = " on " + std::to_string(ranks) + " ranks";
    if (config.output.dump_interval > 0)
      throw std::invalid_argument("[output] dump = " + std::to_string(config.output.dump_interval) +
                                  ": text dumps are written by one-rank runs only; use [output] snapshot (parallel "
                                  "HDF5) to run" + on);
  }
}

struct InitialState {
  PeriodicBox box;
  HostParticles particles;
};

InitialState make_initial_state(const RunConfig& config) {
  InitialState s;
  if (!config.sample.file.empty()) {
    LammpsData data = read_lammps_data(config.sample.file);
    s.box = data.box;
    s.particles = std::move(data.particles);
    flag_particles_by_type(s.particles, data.type, config.sample);
  } else {
    ProgressReporter placing("sample: spheres placed", static_cast<std::size_t>(config.sample.particles),
                             stdout_is_terminal());
    GeneratedSample g = generate_random_cloud(config.sample, config.material.density,
                                              [&placing](std::size_t placed, std::size_t) { placing.update(placed); });
    placing.finish();
    s.box = g.box;
    s.particles = std::move(g.particles);
    std::vector<double> diameters;
    for (double r : s.particles.radius) diameters.push_back(2.0 * r);
    const SizeRatioReach reach = size_ratio_reach(config.sample, diameters);
    if (!reach.reached)
      std::printf("WARNING: [sample] size ratio %g requested, d_max/d_min = %.3g realised with %lld particles: the "
                  "largest sizes (above %g d_max) appear from about %lld particles of this psd on\n",
                  reach.requested, reach.realised, static_cast<long long>(s.particles.size()), kLargestSizes,
                  static_cast<long long>(reach.particles_needed));
  }
  return s;
}

//! Δt = 0.1 sqrt(m_min / K_max) for the deck's material and these particles.
double automatic_timestep(const RunConfig& config, const HostParticles& p) {
  const physics::ElasticMaterial material{config.material.shear_modulus, config.material.poisson_ratio};
  const double m_min = *std::min_element(p.mass.begin(), p.mass.end());
  const double r_max = *std::max_element(p.radius.begin(), p.radius.end());
  return physics::automatic_timestep(material, m_min, r_max);
}

double choose_timestep(const RunConfig& config, const HostParticles& p) {
  const physics::ElasticMaterial material{config.material.shear_modulus, config.material.poisson_ratio};
  const double m_min = *std::min_element(p.mass.begin(), p.mass.end());
  const double r_max = *std::max_element(p.radius.begin(), p.radius.end());
  const double automatic = physics::automatic_timestep(material, m_min, r_max);
  if (!config.timestep) {
    std::printf("timestep: auto, dt = 0.1 sqrt(m_min / K_max) = %.6e s (m_min = %.6e kg, K_max = %.6e N/m)\n",
                automatic, m_min, physics::max_normal_stiffness(material, r_max));
    return automatic;
  }
  const double limit = stable_timestep_limit(automatic);
  if (*config.timestep > limit)
    throw std::invalid_argument(config.input_file + ": [run] timestep = " + fmt(*config.timestep) +
                                " s is above the stable limit " + fmt(limit) + " s (sqrt(m_min / K_max), ten times "
                                "the automatic value " + fmt(automatic) + " s): the run would blow up; allowed "
                                "0 < timestep <= " + fmt(limit) + " s, or \"auto\"");
  if (*config.timestep > automatic)
    std::printf("WARNING: [run] timestep = %.6e s exceeds the automatic value %.6e s (0.1 sqrt(m_min / K_max); "
                "the stable limit, refused above, is %.6e s)\n",
                *config.timestep, automatic, limit);
  return *config.timestep;
}

//! Where the run begins on this rank: a checkpoint (a restart; on several ranks this rank's part)
//! or a fresh sample. `initial.particles`: every particle of the sample or checkpoint on rank 0,
//! none elsewhere until prepare_output(); `initial.box` and `timestep` on every rank.
struct RunStart {
  std::optional<Checkpoint> checkpoint;
  InitialState initial;
  double timestep = 0.0;
  std::string checkpoint_path;  //!< a restart's checkpoint file
};

//! The grid a restart decomposes on (every rank): the deck's, unless it asks for the automatic one
//! on the writer's rank count, where the writer's grid continues. The automatic choice depends on
//! the box, which a triaxial stage has reshaped (and x and y of a lateral servo differ in their
//! last bits): chosen again, it could split another axis, and each rank's lists and ghosts could
//! not come back (a rebuild, another summation order: the restart would not be bitwise).
std::array<int, 3> restart_grid(const RunConfig& config, const Checkpoint* on_root, int ranks) {
  std::array<int, 3> grid = config.domain.grid;
  const bool automatic = grid[0] == 0 && grid[1] == 0 && grid[2] == 0;
  int writer[4] = {0, 0, 0, 0};
  if (on_root) {
    writer[0] = on_root->ranks;
    for (int d = 0; d < 3; ++d) writer[1 + d] = on_root->grid[static_cast<std::size_t>(d)];
  }
  MPI_Bcast(writer, 4, MPI_INT, 0, MPI_COMM_WORLD);
  if (automatic && writer[0] == ranks) grid = {{writer[1], writer[2], writer[3]}};
  return grid;
}

//! A restart: rank 0 reads the file; on several ranks it deals the state out (distribute_checkpoint).
//! A failure to read is reported on every rank, so that none waits for the others.
RunStart read_restart(const RunConfig& config, const std::string& restart, int rank, int ranks) {
  RunStart start;
  std::optional<Checkpoint>& checkpoint = start.checkpoint;
  std::string path;
  try {
    path = std::filesystem::is_directory(restart) ? latest_checkpoint(restart) : restart;
  } catch (const std::runtime_error& e) {
    throw DataError(e.what());
  }
  std::string why;
  if (rank == 0) {
    try {
      checkpoint = load_checkpoint(path);
    } catch (const std::exception& e) {
      why = e.what() + restart_alternatives(path);  // the intact ones beside it, by name
    }
  }
  int failed = rank == 0 && !checkpoint ? 1 : 0;
  MPI_Bcast(&failed, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (failed) throw DataError(rank == 0 ? why : "restart: rank 0 could not read " + path);
  if (rank == 0) start.initial.particles = checkpoint->state.particles.copy_to_host();
  if (ranks > 1) {
    // Every rank learns the box first (the automatic grid depends on it).
    PeriodicBox box = rank == 0 ? checkpoint->state.box : PeriodicBox{};
    MPI_Bcast(&box, static_cast<int>(sizeof(PeriodicBox) / sizeof(double)), MPI_DOUBLE, 0, MPI_COMM_WORLD);
    const comm::Decomposition d(MPI_COMM_WORLD, restart_grid(config, rank == 0 ? &*checkpoint : nullptr, ranks), box);
    const Checkpoint* root_copy = rank == 0 ? &*checkpoint : nullptr;
    Checkpoint part = distribute_checkpoint(root_copy, d);
    checkpoint = std::move(part);
  }
  start.initial.box = checkpoint->state.box;
  start.timestep = checkpoint->state.timestep;
  start.checkpoint_path = path;
  std::printf("restart from %s at step %lld (dt = %.6e s), written on %d rank(s)%s\n", path.c_str(),
              static_cast<long long>(checkpoint->state.step), start.timestep, checkpoint->ranks,
              checkpoint->has_list() ? "" : ": lists rebuilt from the pair records");
  return start;
}

//! A fresh run: the sample is made (or read) on rank 0 only, and dealt out in prepare_output().
RunStart make_sample(const RunConfig& config, int rank) {
  RunStart start;
  on_root(rank, [&] {
    try {
      start.initial = make_initial_state(config);
    } catch (const std::invalid_argument&) {
      throw;
    } catch (const std::runtime_error& e) {  // the data file, or a cloud that cannot be placed
      throw DataError(e.what());
    }
  });
  long long count = static_cast<long long>(start.initial.particles.size());
  MPI_Bcast(&count, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
  if (count == 0) throw std::invalid_argument(config.input_file + ": [sample]: the sample has no particles");
  on_root(rank, [&] { start.timestep = choose_timestep(config, start.initial.particles); });
  MPI_Bcast(&start.timestep, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  MPI_Bcast(&start.initial.box, static_cast<int>(sizeof(PeriodicBox) / sizeof(double)), MPI_DOUBLE, 0,
            MPI_COMM_WORLD);
  return start;
}

//! The sizes of the whole sample (`on_root`: rank 0's particles), on every rank.
SizeStatistics sample_sizes(const HostParticles& on_root, int rank) {
  SizeStatistics sizes;
  if (rank == 0) sizes = size_statistics(on_root);
  MPI_Bcast(&sizes, static_cast<int>(sizeof(SizeStatistics) / sizeof(double)), MPI_DOUBLE, 0, MPI_COMM_WORLD);
  return sizes;
}

//! A list of file names for a message: the first few, then how many more.
std::string some_of(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t k = 0; k < names.size() && k < 6; ++k) s += (k ? ", " : "") + names[k];
  if (names.size() > 6) s += " and " + std::to_string(names.size() - 6) + " more";
  return s;
}

//! The run directory: a fresh run's must hold no polydem output (or --overwrite clears them in
//! phase 2); a restart's run id, when the directory has one, must be the checkpoint's.
//! Rank 0 only. Fills `identity` (what phase 2 writes to run.toml, if `write`) and `to_remove`.
//! That the output directory can be made, without making it (so that --check sees what the
//! run's first write would meet): no name in its path longer than NAME_MAX, and the nearest
//! existing ancestor (or the directory itself) a directory this process may write into.
void check_directory_can_be_made(const RunConfig& config, const std::string& dir) {
  namespace fs = std::filesystem;
  const auto refuse = [&](const std::string& why) {
    throw std::invalid_argument(config.input_file + ": [output] directory = \"" + dir + "\": " + why);
  };
  std::error_code ec;
  const fs::path path = fs::absolute(dir, ec);
  for (const fs::path& part : path)
    if (part.string().size() > NAME_MAX)
      refuse("the name '" + part.string().substr(0, 32) + "...' is " + std::to_string(part.string().size()) +
             " bytes, above the file system's " + std::to_string(NAME_MAX) + " (" + os_reason(ENAMETOOLONG) + ")");
  fs::path existing = path;
  while (!existing.empty() && existing != existing.root_path() && !fs::exists(existing, ec))
    existing = existing.parent_path();
  if (!fs::is_directory(existing, ec))
    refuse("'" + existing.string() + "' is not a directory (" + os_reason(ENOTDIR) + ")");
  if (::access(existing.c_str(), W_OK | X_OK) != 0)
    refuse("cannot write into '" + existing.string() + "' (" + os_reason(errno) + ")");
}

void check_directory(const RunConfig& config, const RunStart& start, bool overwrite, RunIdentity& identity,
                     bool& write, std::vector<std::string>& to_remove) {
  const std::string& dir = config.output.directory;
  check_directory_can_be_made(config, dir);
  const std::vector<std::string> outputs = polydem_outputs(dir);
  if (!start.checkpoint) {
    if (!outputs.empty() && !overwrite)
      throw std::invalid_argument(config.input_file + ": [output] directory = \"" + dir + "\" holds the outputs of an "
                               "earlier run (" + some_of(outputs) + "); a run directory belongs to one run: run with "
                               "--overwrite to remove them (polydem's outputs only; other files stay), choose "
                               "another directory, or continue that run with --restart " + dir);
    if (overwrite) to_remove = outputs;
    identity.run_id = new_run_id();
    write = true;
    return;
  }
  const auto& strings = start.checkpoint->extras.strings;
  const auto own = strings.find("run_id");
  if (overwrite) {
    // A branch into a directory that an earlier run used: cleared first, unless the checkpoint is
    // one of its files.
    std::error_code ec;
    if (std::filesystem::equivalent(std::filesystem::path(start.checkpoint_path).parent_path(), dir, ec))
      throw std::invalid_argument("--overwrite with --restart " + start.checkpoint_path + ": the checkpoint lies in [output] "
                               "directory \"" + dir + "\", which --overwrite would clear; restart without "
                               "--overwrite to continue that run, or into another directory");
    to_remove = outputs;
    identity.run_id = own != strings.end() ? own->second : new_run_id();
    write = true;
    return;
  }
  const std::optional<RunIdentity> existing = read_run_identity(dir);
  if (existing) {
    if (own == strings.end())
      throw std::invalid_argument("restart: checkpoint '" + start.checkpoint_path + "' records no run id (written by "
                               "an earlier polydem), and [output] directory \"" + dir + "\" belongs to run " +
                               existing->run_id + " (" + kRunIdentityFile + "): continue it into another directory");
    if (own->second != existing->run_id)
      throw std::invalid_argument("restart: checkpoint '" + start.checkpoint_path + "' belongs to run " + own->second +
                               ", [output] directory \"" + dir + "\" to run " + existing->run_id + " (" +
                               kRunIdentityFile + "): its outputs would mix two runs; restart into another "
                               "(or an empty) directory, add --overwrite to clear this one first, or restart that "
                               "run's own checkpoint");
    identity = *existing;
    write = false;
    return;
  }
  // No identity yet: a new branch of the checkpoint's run (an empty directory), or a directory of
  // an earlier polydem. The directory takes the checkpoint's run id.
  identity.run_id = own != strings.end() ? own->second : new_run_id();
  write = true;
  if (!outputs.empty())
    std::printf("restart: [output] directory \"%s\" records no run identity (%s missing: an earlier polydem); "
                "not checked\n", dir.c_str(), kRunIdentityFile);
}

//! The deck against the checkpoint (one line per difference; refused ones throw).
//! Returns whether the run is complete (DeckReview::run_complete).
bool review_restart(const RunConfig& config, const RunStart& start, std::size_t particles) {
  const Checkpoint& c = *start.checkpoint;
  CheckpointPosition at;
  at.stage = static_cast<std::size_t>(c.extras.numbers.at("stage"));
  at.stage_complete = c.extras.numbers.count("stage_complete") && c.extras.numbers.at("stage_complete") != 0.0;
  // A periodic checkpoint on a run stage's last step is that stage's end too: what is left to
  // run is the later stages (a deck without any has nothing to run, as for a stage-end one).
  if (!at.stage_complete && at.stage < config.stages.size() && config.stages[at.stage].type == "run" &&
      c.extras.numbers.count("stage_first_step") &&
      c.state.step - static_cast<std::int64_t>(c.extras.numbers.at("stage_first_step")) >=
          config.stages[at.stage].steps)
    at.stage_complete = true;
  at.timestep = c.state.timestep;
  at.friction = c.friction;
  at.particles = static_cast<long long>(particles);
  const DeckReview review = review_restart_deck(config, c.extras.strings, at);
  if (!review.lines.empty()) {
    std::printf("restart: the deck against checkpoint %s:\n", start.checkpoint_path.c_str());
    for (const std::string& line : review.lines) std::printf("  %s\n", line.c_str());
  }
  if (!review.refused.empty()) {
    std::string why = config.input_file + ": restart from '" + start.checkpoint_path + "': the deck asks for what the "
                      "checkpoint cannot honour:";
    for (const std::string& line : review.refused) why += "\n  " + line;
    throw std::invalid_argument(why);
  }
  // The time step continues: it must still be stable for the deck's material.
  const double automatic = automatic_timestep(config, start.initial.particles);
  const double limit = stable_timestep_limit(automatic);
  if (c.state.timestep > limit)
    throw std::invalid_argument(config.input_file + ": restart: the checkpoint's time step " + fmt(c.state.timestep) +
                                " s is above the stable limit " + fmt(limit) + " s of the deck's [material] (ten "
                                "times its automatic value " + fmt(automatic) + " s)");
  return review.run_complete;
}

//! The density of the deck against the masses of the particles: left out with a sample file, it
//! is the file's (Σ m / Σ V); given, a disagreement with the file's masses is a warning.
void resolve_density(RunConfig& config, const RunStart& start, int rank) {
  double density = config.material.density;
  if (rank == 0 && !config.material.density_given) {
    density = mass_density(start.initial.particles);
    std::printf("material: density %.6g kg/m^3, from the masses of the sample (the deck gives none)\n", density);
  } else if (rank == 0 && !start.checkpoint && !config.sample.file.empty()) {
    const double off = largest_density_difference(start.initial.particles, config.material.density);
    if (off > 1e-6)
      std::printf("WARNING: [material] density = %g kg/m^3 disagrees with the masses of [sample] file \"%s\" (by up "
                  "to %.3g relative; their density is %.6g kg/m^3): the masses are the file's, the deck's density "
                  "sets the inertial numbers only; leave [material] density out to take the file's\n",
                  config.material.density, config.sample.file.c_str(), off, mass_density(start.initial.particles));
  }
  MPI_Bcast(&density, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  config.material.density = density;
}

//! The box against the largest cut-off (2 r_max + skin), the subdomains against the largest ghost
//! halo (the same), as the first neighbor build and ghost exchange will check them.
void check_box(const RunConfig& config, const PeriodicBox& box, const SizeStatistics& sizes, double skin,
               const comm::Decomposition& decomposition) {
  const double cutoff = sizes.d_max + skin;
  static const char* axis = "xyz";
  for (int d = 0; d < 3; ++d)
    if (box.length[d] < 2.0 * cutoff)
      throw std::invalid_argument(
          config.input_file + ": [sample]: the box side " + fmt(box.length[d]) + " m along " + axis[d] +
          " is under twice the largest cut-off " + fmt(cutoff) + " m (d_max " + fmt(sizes.d_max) + " m + skin " +
          fmt(skin) + " m): the largest particle is too large for the periodic box; use more particles ([sample] "
          "particles) or a smaller [neighbor] skin");
  decomposition.require_fits(box, cutoff);
}

//! The overlaps of the starting configuration against [run] max_overlap (the run's safety check
//! would stop it at its first check).
void check_overlaps(const RunConfig& config, const RunStart& start) {
  const WorstOverlap w = worst_overlap(start.initial.box, start.initial.particles);
  if (w.ratio > config.max_overlap) {
    const std::string source = start.checkpoint ? "checkpoint '" + start.checkpoint_path + "'"
                               : config.sample.file.empty() ? std::string("the generated sample")
                                                            : "[sample] file \"" + config.sample.file + "\"";
    throw std::invalid_argument(config.input_file + ": " + source + ": particles id " + std::to_string(w.id_i) +
                                " and id " + std::to_string(w.id_j) + " overlap by " + fmt(w.overlap) + " m, " +
                                fmt(w.ratio) + " of the smaller radius, above [run] max_overlap = " +
                                fmt(config.max_overlap) + " (the worst pair; allowed 0 < max_overlap <= 1)");
  }
}

//! Everything phase 1 establishes, for the later phases (--check stops after it).
struct CheckedStart {
  RunConfig config;  //!< the deck, with the density resolved (resolve_density)
  RunStart start;
  std::optional<comm::Decomposition> decomposition;
  SizeStatistics sizes;
  std::size_t sample_size = 0;  //!< rank 0: the whole sample's; elsewhere 0
  std::shared_ptr<ContactModule> contacts;
  RunIdentity identity;            //!< rank 0
  bool write_identity = false;     //!< rank 0: phase 2 writes run.toml
  std::vector<std::string> to_remove;  //!< rank 0: --overwrite
  //! A restart from a checkpoint at the end of its run's last stage (every rank): nothing to run.
  bool run_complete = false;
};

std::shared_ptr<ContactModule> make_contacts(const RunConfig& config, double d_min, const Checkpoint* checkpoint,
                                             const comm::Decomposition& decomposition);

//! Phase 1: every check, on every rank alike; nothing is written.
CheckedStart check_start(const RunConfig& deck, const std::string& restart, bool overwrite, int rank, int ranks) {
  CheckedStart c;
  c.config = deck;
  RunConfig& config = c.config;
  check_deck_for_ranks(config, ranks);
  if (restart.empty()) on_root(rank, [&] { check_directory(config, c.start, overwrite, c.identity, c.write_identity, c.to_remove); });
  c.start = restart.empty() ? make_sample(config, rank) : read_restart(config, restart, rank, ranks);
  RunStart& start = c.start;
  resolve_density(config, start, rank);
  if (start.checkpoint) {
    on_root(rank, [&] {
      check_directory(config, start, overwrite, c.identity, c.write_identity, c.to_remove);
      c.run_complete = review_restart(config, start, start.initial.particles.size());
    });
    int complete = c.run_complete ? 1 : 0;
    MPI_Bcast(&complete, 1, MPI_INT, 0, MPI_COMM_WORLD);
    c.run_complete = complete != 0;
  }
  // A restart on several ranks: the grid read_restart dealt the particles out on.
  const std::array<int, 3> grid = start.checkpoint && ranks > 1
                                      ? restart_grid(config, rank == 0 ? &*start.checkpoint : nullptr, ranks)
                                      : config.domain.grid;
  c.decomposition.emplace(MPI_COMM_WORLD, grid, start.initial.box);
  c.sizes = sample_sizes(start.initial.particles, rank);
  c.sample_size = start.initial.particles.size();
  const double skin = start.checkpoint ? start.checkpoint->skin : config.neighbor.skin * c.sizes.d_min;
  check_box(config, start.initial.box, c.sizes, skin, *c.decomposition);
  on_root(rank, [&] { check_overlaps(config, start); });
  const Checkpoint* checkpoint = start.checkpoint ? &*start.checkpoint : nullptr;
  c.contacts = make_contacts(config, c.sizes.d_min, checkpoint, *c.decomposition);
  if (rank == 0) {
    c.identity.deck = config.input_file;
    c.identity.deck_hash = deck_hash(config);
    const HostParticles& p = start.initial.particles;
    std::string bytes;
    for (std::size_t i = 0; i < p.size(); ++i) {
      bytes.append(reinterpret_cast<const char*>(&p.id[i]), sizeof(GlobalId));
      bytes.append(reinterpret_cast<const char*>(&p.radius[i]), sizeof(double));
      bytes.append(reinterpret_cast<const char*>(&p.mass[i]), sizeof(double));
      bytes.append(reinterpret_cast<const char*>(p.position[i].data()), 3 * sizeof(double));
    }
    if (c.identity.sample_hash.empty()) c.identity.sample_hash = fnv1a_hex(bytes.data(), bytes.size());
    if (c.identity.particles == 0) c.identity.particles = static_cast<std::int64_t>(p.size());
  }
  return c;
}

// --- 2. Prepare the state ------------------------------------------------------------------------

//! Inputs are valid and the sample exists: only now is the output directory touched. Writes
//! initial.data for a fresh run and deals a fresh sample out to the ranks. Returns the directory.
std::filesystem::path prepare_output(const RunConfig& config, CheckedStart& checked, int rank, int ranks) {
  RunStart& start = checked.start;
  const comm::Decomposition& decomposition = *checked.decomposition;
  const std::filesystem::path out_dir(config.output.directory);
  if (rank == 0) {
    if (!checked.to_remove.empty()) {
      remove_outputs(out_dir.string(), checked.to_remove);
      std::printf("--overwrite: removed %zu output(s) of an earlier run from %s/\n", checked.to_remove.size(),
                  out_dir.string().c_str());
    }
    create_output_directory(out_dir.string());
    if (checked.write_identity) write_run_identity(out_dir.string(), checked.identity);
  }
  if (ranks > 1) MPI_Barrier(MPI_COMM_WORLD);  // the directory exists before any rank writes into it
  InitialState& initial = start.initial;
  if (!start.checkpoint && rank == 0)
    write_lammps_data((out_dir / "initial.data").string(), initial.box, initial.particles,
                      "polydem initial configuration");
  if (ranks > 1) {
    if (!start.checkpoint) initial.particles = comm::scatter_particles(initial.particles, initial.box, decomposition);
    std::printf("domain: %s over %d ranks\n", decomposition.describe().c_str(), ranks);
  }
  return out_dir;
}

//! The run state on this rank: the checkpoint's, or this rank's part of the sample at step 0.
Simulation make_simulation(const RunConfig& config, const RunStart& start) {
  IntegratorSettings integrator;
  integrator.gravity = Vec3{{config.gravity[0], config.gravity[1], config.gravity[2]}};
  SimulationState state;
  if (start.checkpoint) {
    state = start.checkpoint->state;
  } else {
    state.box = start.initial.box;
    state.timestep = start.timestep;
    state.particles.copy_from_host(start.initial.particles);
  }
  state.comm = MPI_COMM_WORLD;
  return Simulation(std::move(state), integrator);
}

// --- 3. Assemble what outlives a stage -----------------------------------------------------------

//! The contact module of the deck; for a restart with the checkpoint's search (the lists must be
//! rebuilt exactly as the interrupted run built them) and its contact state restored.
std::shared_ptr<ContactModule> make_contacts(const RunConfig& config, double d_min, const Checkpoint* checkpoint,
                                             const comm::Decomposition& decomposition) {
  ContactSettings contact;
  contact.method = config.neighbor.method;
  contact.levels = config.neighbor.levels;
  contact.halo_levels = config.neighbor.levels;
  contact.level_diameters = config.neighbor.level_diameters;
  contact.skin = config.neighbor.skin * d_min;
  contact.max_overlap_ratio = config.max_overlap;
  contact.check_interval = config.check_interval;
  contact.halo = config.domain.halo == "single" ? comm::HaloMode::single : comm::HaloMode::multi;
  if (checkpoint) {
    contact.method = checkpoint->neighbor_method;
    contact.skin = checkpoint->skin;
    if (contact.method == "multi" && contact.level_diameters.empty()) contact.levels = checkpoint->neighbor_levels;
  }
  const physics::ElasticMaterial material{config.material.shear_modulus, config.material.poisson_ratio};
  auto contacts = std::make_shared<ContactModule>(
      contact, physics::make_hertz_mindlin_params(material, config.material.restitution,
                                                  config.material.tangential_damping, config.material.friction,
                                                  config.material.tangential_update == "lammps2021"
                                                      ? physics::TangentialUpdate::lammps2021
                                                      : physics::TangentialUpdate::time_consistent));
  // One rank or many, the same path: with one rank the exchange sends nothing.
  contacts->set_exchange(std::make_shared<comm::GhostExchange>(decomposition, config.domain.gpu_aware));
  if (checkpoint) {
    try {
      restore_contacts(*checkpoint, *contacts);
    } catch (const std::runtime_error& e) {
      throw DataError(e.what());
    }
  }
  return contacts;
}

void print_sample(std::size_t sample_size, const SizeStatistics& sizes) {
  std::printf("sample: %zu particles, d_min = %.6g m, d50 (by volume) = %.6g m, d_max = %.6g m, "
              "volume-weighted mean d = %.6g m\n",
              sample_size, sizes.d_min, sizes.d50, sizes.d_max, sizes.d_volume_mean);
}

//! The writers of the run, shared by its stages.
struct RunOutputs {
  std::filesystem::path directory;
  //! What every checkpoint carries besides the stage's state: the run id and the deck's values.
  std::map<std::string, std::string> identity;
  std::string thermo_csv;
  std::shared_ptr<DumpOutput> dump;           //!< [output] dump > 0 only
  std::shared_ptr<TimeSeriesFile> series;     //!< rank 0 only
  std::shared_ptr<SnapshotWriter> snapshots;  //!< [output] snapshot or snapshot_strain only
  std::shared_ptr<CheckpointWriter> checkpoints;
};

//! Time series and distributions: a fresh run replaces an earlier run's; a restart keeps the rows
//! up to its checkpoint's step (what the interrupted run wrote after it is dropped).
RunOutputs open_outputs(const RunConfig& config, const std::filesystem::path& out_dir, const Checkpoint* checkpoint,
                        const std::shared_ptr<ContactModule>& contacts, const std::string& run_id, int rank) {
  RunOutputs o;
  o.directory = out_dir;
  o.identity["run_id"] = run_id;
  record_deck(config, o.identity);
  o.thermo_csv = (out_dir / "thermo.csv").string();
  if (config.output.dump_interval > 0)
    o.dump = std::make_shared<DumpOutput>(out_dir.string(), config.output.dump_interval, config.output.dump_fields,
                                          [contacts](const SimulationState& s) { return contacts->contact_counts(s); });
  if (rank == 0) {
    o.series = std::make_shared<TimeSeriesFile>((out_dir / "series.h5").string());
    if (!checkpoint) {
      for (const char* name : {"thermo.csv", "series.h5", "force_distribution.csv", "connectivity.csv"})
        std::filesystem::remove(out_dir / name);
    } else {
      // At the checkpoint's step, the rows of its stage (number s + 1) and earlier ones: the
      // next stage's first rows at that step are written again when it starts.
      const std::int64_t step = checkpoint->state.step;
      const std::int64_t stage = static_cast<std::int64_t>(checkpoint->extras.numbers.at("stage")) + 1;
      truncate_csv_after_step(o.thermo_csv, RowsToKeep{0, step, ThermoOutput::base_columns, stage});
      for (const char* name : {"force_distribution.csv", "connectivity.csv"})
        truncate_csv_after_step((out_dir / name).string(), RowsToKeep{1, step, 0, stage});
      o.series->adopt_csv(o.thermo_csv);
    }
  }
  if (config.output.snapshot_interval > 0 || config.output.snapshot_strain > 0.0)
    o.snapshots = std::make_shared<SnapshotWriter>(
        out_dir.string(), MPI_COMM_WORLD, checkpoint ? SnapshotWriter::Series::continued : SnapshotWriter::Series::fresh);
  o.checkpoints = std::make_shared<CheckpointWriter>(out_dir.string(), config.output.keep_checkpoints, MPI_COMM_WORLD);
  return o;
}

// --- 4. Run each stage ---------------------------------------------------------------------------

//! What drives the box in a stage: a servo (isotropic, equilibrate), the triaxial loading, or
//! neither (run).
struct Loading {
  std::shared_ptr<IsotropicServo> servo;
  std::shared_ptr<TriaxialLoading> triaxial;
  //! The module whose state a checkpoint carries (null in a run stage).
  std::shared_ptr<StepModule> module() const {
    return triaxial ? std::static_pointer_cast<StepModule>(triaxial) : std::static_pointer_cast<StepModule>(servo);
  }
  double command_seconds() const {
    return triaxial ? triaxial->command_seconds() : servo ? servo->command_seconds() : 0.0;
  }
};

//! The stage's loading, added to `simulation` (a run stage sets the box's strain rate instead).
Loading add_loading(const RunConfig& config, const StageConfig& stage, const SizeStatistics& sizes,
                    Simulation& simulation, const std::shared_ptr<ContactModule>& contacts) {
  Loading loading;
  if (stage.type == "triaxial") {
    TriaxialSettings settings;
    settings.lateral = stage.lateral;
    settings.target_pressure = stage.pressure;
    settings.lateral_stress = stage.lateral_stress;
    settings.target_axial_strain = stage.axial_strain;
    settings.wall_seconds = stage.wall_time;
    settings.relaxation = stage.relaxation;
    settings.control_interval = stage.control_interval;
    settings.density = config.material.density;
    // ε̇1 from the inertial number with the chosen diameter. d̄ (over the particles with at
    // least 2 contacts) is measured by the module at its set-up, once the contact module has
    // built the lists (a restart from pair records rebuilds them there); a resumed stage keeps
    // the d̄ of its start.
    const double density = config.material.density;
    const auto rate_for = [stage, density](double d) {
      const double rate = stage.inertial_number * std::sqrt(stage.pressure / density) / d;
      std::printf("  triaxial (%s): I_%s = %g, d = %.6g m, axial strain rate %.6g 1/s, to eps_1 = %g\n",
                  stage.lateral.c_str(), stage.diameter.c_str(), stage.inertial_number, d, rate, stage.axial_strain);
      return rate;
    };
    if (stage.diameter == "dbar") {
      settings.diameter_at_start = [contacts, sizes, density](const SimulationState& st) {
        const StrainReference now{st.box.length, st.box.volume()};
        return measure(st, *contacts, sizes, now, density, false).diameter_bar;
      };
      settings.axial_strain_rate_for = rate_for;
    } else {
      settings.axial_strain_rate = rate_for(stage.diameter == "dmax" ? sizes.d_max : sizes.d50);
    }
    loading.triaxial = std::make_shared<TriaxialLoading>(settings, contacts);
    simulation.add_module(loading.triaxial);
  } else if (stage.type == "run") {
    simulation.state().box.strain_rate = Vec3{{stage.strain_rate[0], stage.strain_rate[1], stage.strain_rate[2]}};
  } else {  // isotropic, equilibrate: the servo drives the box and ends the stage
    IsotropicServoSettings settings;
    settings.servo.target_stress = stage.pressure;
    settings.servo.max_inertial_number = stage.max_inertial_number;
    settings.servo.settle_inertial_number = stage.settle_inertial_number;
    settings.servo.relaxation = stage.relaxation;
    settings.criteria.stress_tolerance = stage.tolerance;
    settings.criteria.unbalanced_force = stage.unbalanced_force;
    settings.criteria.kinetic_energy = stage.kinetic_energy;
    settings.density = config.material.density;
    settings.sizes = sizes;
    loading.servo = std::make_shared<IsotropicServo>(settings, contacts);
    simulation.add_module(loading.servo);
  }
  return loading;
}

//! Where a stage begins: its index s (from 0), its first step, and the reference its strains are
//! measured from: the box at its start; a resumed stage's from the checkpoint, not the box at the
//! restart.
struct StageStart {
  std::size_t s = 0;
  std::int64_t first_step = 0;
  StrainReference reference;
};

StageStart stage_start(std::size_t s, const Simulation& simulation, const Checkpoint* resumed) {
  const PeriodicBox& box = simulation.state().box;
  StageStart at{s, simulation.state().step, StrainReference{box.length, box.volume()}};
  if (!resumed) return at;
  const auto& n = resumed->extras.numbers;
  at.first_step = static_cast<std::int64_t>(n.at("stage_first_step"));
  if (n.count("stage_length_z")) {
    PeriodicBox start = box;
    start.length = Vec3{{n.at("stage_length_x"), n.at("stage_length_y"), n.at("stage_length_z")}};
    at.reference = StrainReference{start.length, start.volume()};
  }
  return at;
}

//! The stage's thermo columns: the stage number, then the diagnostics.
ThermoColumns stage_columns(const RunConfig& config, const StageStart& at, const SizeStatistics& sizes,
                            const std::shared_ptr<ContactModule>& contacts) {
  ThermoColumns columns;
  columns.names = diagnostic_columns();
  columns.names.insert(columns.names.begin(), "stage");  // column ThermoOutput::base_columns
  columns.terminal = {"p", "eta", "eps_v", "solid_fraction", "z_mech", "unbalanced_force", "max_overlap"};
  const double density = config.material.density;
  const bool kinetic = config.output.kinetic_stress;
  const StrainReference reference = at.reference;
  const std::size_t s = at.s;
  columns.values = [contacts, sizes, reference, density, kinetic, s](const SimulationState& st) {
    std::vector<double> v = diagnostic_values(measure(st, *contacts, sizes, reference, density, kinetic));
    v.insert(v.begin(), static_cast<double>(s + 1));
    return v;
  };
  return columns;
}

//! How the stage ends, for the progress line's ETA: a triaxial stage at its axial strain (or its
//! max_steps, or wall_time), a servo at an equilibrium no rate foretells, a run at its steps.
StageEnd stage_end(const StageConfig& stage, const Loading& loading) {
  StageEnd end;
  if (const std::shared_ptr<TriaxialLoading> triaxial = loading.triaxial) {
    end.kind = StageEnd::Kind::measure;
    end.measure_name = "axial strain";
    const double target = stage.axial_strain;
    end.fraction = [triaxial, target](const SimulationState& st) { return triaxial->axial_strain(st) / target; };
    end.wall_seconds = stage.wall_time;
  } else if (loading.servo) {
    end.kind = StageEnd::Kind::unforeseeable;
  }
  return end;
}

//! The stage's outputs (thermo, distributions, snapshots, checkpoints), added to `simulation`.
//! Returns the stage and servo state that a checkpoint of this stage carries.
CheckpointOutput::ExtrasSource add_stage_outputs(const RunConfig& config, const StageStart& at, const Loading& loading,
                                                 const SizeStatistics& sizes, const RunOutputs& outputs, int rank,
                                                 Simulation& simulation, const std::shared_ptr<ContactModule>& contacts) {
  const StageConfig& stage = config.stages[at.s];
  const std::shared_ptr<TriaxialLoading> triaxial = loading.triaxial;
  // Every rank computes the (collective) thermo values; rank 0 prints and writes them.
  const auto thermo = std::make_shared<ThermoOutput>(config.output.thermo_interval,
                                                     rank == 0 ? outputs.thermo_csv : std::string(), at.first_step,
                                                     stage.steps, rank == 0, stage_columns(config, at, sizes, contacts),
                                                     outputs.series);
  thermo->set_stage_end(stage_end(stage, loading));
  simulation.add_module(thermo);
  if (triaxial && !config.output.distribution_strains.empty())
    simulation.add_module(std::make_shared<DistributionOutput>(
        outputs.directory.string(), config.output.distribution_strains, config.output.distribution_bin,
        static_cast<int>(at.s + 1), contacts,
        [triaxial](const SimulationState& st) { return triaxial->axial_strain(st); }, simulation.state().step));
  if (outputs.snapshots) {
    // By steps in every stage; by axial strain in triaxial stages.
    SnapshotOutput::StrainMeasure strain;
    if (triaxial && config.output.snapshot_strain > 0.0)
      strain = [triaxial](const SimulationState& st) { return triaxial->axial_strain(st); };
    if (config.output.snapshot_interval > 0 || strain)
      simulation.add_module(std::make_shared<SnapshotOutput>(outputs.snapshots, config.output.snapshot_interval,
                                                             contacts, strain, config.output.snapshot_strain));
  }
  const auto extras = [at, stage_module = loading.module(), identity = outputs.identity](const SimulationState&) {
    CheckpointExtras e;
    e.strings = identity;
    e.numbers["stage"] = static_cast<double>(at.s);
    e.numbers["stage_first_step"] = static_cast<double>(at.first_step);
    e.numbers["stage_length_x"] = at.reference.length[0];
    e.numbers["stage_length_y"] = at.reference.length[1];
    e.numbers["stage_length_z"] = at.reference.length[2];
    if (stage_module) stage_module->save_state(e.numbers);
    return e;
  };
  if (config.output.checkpoint_interval > 0)
    simulation.add_module(
        std::make_shared<CheckpointOutput>(outputs.checkpoints, config.output.checkpoint_interval, contacts, extras));
  return extras;
}

//! The end of a stage on the terminal (the shear's result, or the servo's equilibrium), and the
//! box's deformation stopped.
void report_stage_end(const RunConfig& config, const StageConfig& stage, const Loading& loading, std::int64_t taken,
                      const SizeStatistics& sizes, Simulation& simulation, const ContactModule& contacts) {
  if (const auto& triaxial = loading.triaxial) {
    const StrainReference ref{simulation.state().box.length, simulation.state().box.volume()};
    const Diagnostics d = measure(simulation.state(), contacts, sizes, ref, config.material.density, false);
    std::printf("  end of shear after %lld steps%s: eps_1 = %.5f, eta = q/p = %.4f, phi = %.4f, Z_mech = %.3f, "
                "f_NR = %.3f\n",
                static_cast<long long>(taken), triaxial->out_of_time() ? " (wall-time budget)" : "",
                triaxial->axial_strain(simulation.state()), d.eta, d.solid_fraction, d.mechanical_coordination,
                d.non_rattler_fraction);
    if (stage.lateral == "constant_p")
      std::printf("  servo quality after eps_1 = 0.1 %%: |p - p'|/p' rms %.3e, max %.3e (a command every %lld steps)\n",
                  triaxial->quality().rms(), triaxial->quality().max_error,
                  static_cast<long long>(triaxial->control_interval()));
    simulation.state().box.strain_rate = Vec3{{0.0, 0.0, 0.0}};
  }
  if (const auto& servo = loading.servo) {
    const Diagnostics& d = servo->last_check();
    if (servo->converged())
      std::printf("  at equilibrium after %lld steps: p = %.6g Pa, phi = %.4f, Z = %.3f, Z_mech = %.3f, "
                  "unbalanced force %.2e\n",
                  static_cast<long long>(taken), d.p, d.solid_fraction, d.coordination, d.mechanical_coordination,
                  d.unbalanced_force);
    else
      std::printf("  WARNING: no equilibrium within max_steps = %lld (last check: p = %.6g Pa, unbalanced "
                  "force %.2e); going on\n",
                  static_cast<long long>(stage.steps), d.p, d.unbalanced_force);
    simulation.state().box.strain_rate = Vec3{{0.0, 0.0, 0.0}};
  }
}

//! A checkpoint at the end of stage s starts the next one afresh (a series of runs branching from
//! one prepared sample: same checkpoint, other settings for the later stages).
void write_stage_checkpoint(std::size_t s, std::size_t stages, const RunOutputs& outputs,
                            const Simulation& simulation, const ContactModule& contacts) {
  CheckpointExtras e;
  e.strings = outputs.identity;
  e.numbers["stage"] = static_cast<double>(s);
  e.numbers["stage_first_step"] = static_cast<double>(simulation.state().step);
  e.numbers["stage_complete"] = 1.0;
  const std::string path = outputs.checkpoints->write(simulation.state(), contacts, e);
  if (s + 1 < stages)
    std::printf("  end of stage %zu: checkpoint %s (--restart it to run stage %zu on, with other settings "
                "if wanted)\n",
                s + 1, path.c_str(), s + 2);
  else  // the last stage: a restart from it runs only the stages that a deck adds after this one
    std::printf("  end of stage %zu: checkpoint %s (the last stage: the state at the end of the run; --restart "
                "it with a deck of more than %zu stages to go on from here)\n",
                s + 1, path.c_str(), stages);
}

//! Stage s, from its modules to its report. `resumed`: the checkpoint taken in the middle of this
//! stage (a restart), else null. Returns false when the run stops early (a signal or the
//! wall-time budget), after writing a checkpoint.
bool run_stage(const RunConfig& config, std::size_t s, const Checkpoint* resumed, const SizeStatistics& sizes,
               const RunOutputs& outputs, int rank, Simulation& simulation,
               const std::shared_ptr<ContactModule>& contacts, RunSummary& summary) {
  const StageConfig& stage = config.stages[s];
  const StageStart at = stage_start(s, simulation, resumed);
  std::printf("stage %zu/%zu: %s, %lld steps%s\n", s + 1, config.stages.size(), stage.type.c_str(),
              static_cast<long long>(stage.steps), resumed ? " (resumed)" : "");
  if (stage.friction && !resumed) {
    contacts->set_friction(*stage.friction);
    std::printf("  friction = %g\n", *stage.friction);
  }
  simulation.clear_modules();
  simulation.add_module(contacts);
  const Loading loading = add_loading(config, stage, sizes, simulation, contacts);
  if (outputs.dump) simulation.add_module(outputs.dump);
  const auto extras = add_stage_outputs(config, at, loading, sizes, outputs, rank, simulation, contacts);
  simulation.add_module(std::make_shared<StopOnSignal>(MPI_COMM_WORLD));
  if (resumed) {
    if (loading.module()) loading.module()->restore_state(resumed->extras.numbers);
    simulation.resume();  // no force pass: the checkpoint's forces continue the run bitwise
  } else {
    simulation.setup();
  }
  const std::int64_t remaining = stage.steps - (simulation.state().step - at.first_step);
  const PhaseTimes before = contacts->phase_times();
  const comm::ExchangeStats exchange_before = contacts->exchange()->stats();
  const double servo_before = loading.command_seconds();
  FencedClock stage_clock;
  const std::int64_t taken = simulation.run(remaining);
  clear_progress_line();
  print_time_split(stage_clock.lap(), before, contacts->phase_times(), taken, simulation.state(),
                   loading.module() ? loading.command_seconds() - servo_before : -1.0);
  print_comm_split(before, contacts->phase_times(), exchange_before, contacts->exchange()->stats(), taken,
                   contacts->exchange()->decomposition().ranks());
  summary.steps += taken;
  if (outputs.series) outputs.series->write();
  const bool out_of_time = loading.triaxial && loading.triaxial->out_of_time();
  // The signal may have reached another rank only: its name comes from every rank.
  const int signal_number = stop_signal_on_any_rank(MPI_COMM_WORLD);
  if (signal_number != 0 || out_of_time) {
    const std::string why = out_of_time ? "wall-time budget used" : "stopped by " + signal_name(signal_number);
    const std::string path = outputs.checkpoints->write(simulation.state(), *contacts, extras(simulation.state()));
    std::printf("%s: checkpoint %s written at step %lld; continue with --restart %s\n", why.c_str(), path.c_str(),
                static_cast<long long>(simulation.state().step), outputs.directory.string().c_str());
    summary.stopped_early = true;
    summary.out_of_time = out_of_time;
    return false;
  }
  report_stage_end(config, stage, loading, taken, sizes, simulation, *contacts);
  if (config.output.stage_checkpoints)
    write_stage_checkpoint(s, config.stages.size(), outputs, simulation, *contacts);
  return true;
}

// --- 5. Finish -----------------------------------------------------------------------------------

//! After a safety stop: the state that failed the check is kept for inspection (the error then
//! goes up).
void keep_stopped_state(const RunOutputs& outputs, Simulation& simulation, int rank) {
  clear_progress_line();
  if (outputs.series) outputs.series->write();
  SimulationState& failed = simulation.state();
  const std::string path = (outputs.directory / "final.data").string();
  const HostParticles all = comm::gather_particles(failed.particles, MPI_COMM_WORLD);
  if (rank == 0) {
    write_lammps_data(path, failed.box, all, "polydem state at safety stop");
    std::fprintf(stderr, "polydem: state at the stop written to %s\n", path.c_str());
  }
  // Every rank ends with the same error at about the same time: main() reports it once.
  MPI_Barrier(MPI_COMM_WORLD);
}

//! After a write the OS refused (full disk, file size limit) on one rank: the state is saved as
//! final.data if that still fits, and the error goes up saying where it is (or that it could
//! not be saved) and which checkpoint a restart would take. On several ranks the failure may be
//! one rank's alone while the others wait in a collective: the error goes up as it is (main ends
//! every rank).
[[noreturn]] void keep_state_after_write_error(const WriteError& error, const RunOutputs& outputs,
                                               Simulation& simulation, int ranks) {
  if (ranks > 1) throw error;
  SimulationState& state = simulation.state();
  const std::string path = (outputs.directory / "final.data").string();
  const std::string step = std::to_string(static_cast<long long>(state.step));
  std::string where;
  try {
    const HostParticles all = state.particles.copy_to_host();
    write_lammps_data(path, state.box, all, "polydem state at step " + step + ", after a failed write");
    where = "the state at step " + step + " is saved in " + path;
  } catch (const std::exception& e) {
    where = "the state at step " + step + " could not be saved either (" + e.what() + ")";
  }
  try {
    where += "; the newest complete checkpoint is " + latest_checkpoint(outputs.directory.string()) +
             " (--restart " + outputs.directory.string() + ")";
  } catch (const std::exception&) {
    where += "; no checkpoint was written";
  }
  throw WriteError(std::string(error.what()) + "; " + where);
}

//! The stages from the first one to run (0 for a fresh run; a checkpoint's own stage, or the one
//! after it for a stage-end checkpoint) to the last one or an early stop.
void run_stages(const RunConfig& config, const Checkpoint* checkpoint, const SizeStatistics& sizes,
                const RunOutputs& outputs, int rank, int ranks, double automatic, Simulation& simulation,
                const std::shared_ptr<ContactModule>& contacts, RunSummary& summary) {
  const bool after_stage = checkpoint && checkpoint->extras.numbers.count("stage_complete") &&
                           checkpoint->extras.numbers.at("stage_complete") != 0.0;
  const std::size_t first_stage =
      checkpoint ? static_cast<std::size_t>(checkpoint->extras.numbers.at("stage")) + (after_stage ? 1 : 0) : 0;
  try {
    for (std::size_t s = first_stage; s < config.stages.size(); ++s) {
      const Checkpoint* resumed = s == first_stage && !after_stage ? checkpoint : nullptr;
      if (!run_stage(config, s, resumed, sizes, outputs, rank, simulation, contacts, summary)) return;
    }
  } catch (const SafetyStop& e) {
    keep_stopped_state(outputs, simulation, rank);
    const double dt = simulation.state().timestep;
    throw SafetyStop(std::string(e.what()) + " [time step " + fmt(dt) + " s; its stable limit " +
                     fmt(stable_timestep_limit(automatic)) + " s, the automatic value " + fmt(automatic) + " s]");
  } catch (const WriteError& e) {
    keep_state_after_write_error(e, outputs, simulation, ranks_of(MPI_COMM_WORLD));
  } catch (const std::runtime_error& e) {
    // A box, cut-off or ghost error in the middle of a run: particles that moved too far in a step
    // (the usual cause: a time step too large). On one rank the state is kept as at a safety stop;
    // on several the error may be one rank's, and keeping it would wait for the others.
    if (ranks == 1) keep_stopped_state(outputs, simulation, rank);
    const double dt = simulation.state().timestep;
    throw std::runtime_error(std::string(e.what()) + " [at step " + std::to_string(simulation.state().step) +
                             ", time step " + fmt(dt) + " s: the stable limit is " +
                             fmt(stable_timestep_limit(automatic)) + " s, the automatic value " + fmt(automatic) +
                             " s" + (dt > automatic ? "; lower [run] timestep" : "") + "]");
  }
}

//! The end of a run that took all its stages: final.data with every particle in the box.
void finish_run(const RunOutputs& outputs, Simulation& simulation, const ContactModule& contacts, int rank) {
  std::printf("neighbor list rebuilds: %lld\n", contacts.rebuilds());
  SimulationState& final_state = simulation.state();
  wrap_positions(final_state.box, final_state.particles.position, final_state.particles.size());
  // By global id, whatever the rank count: runs on different rank counts compare line by line.
  {
    const HostParticles all = comm::gather_particles(final_state.particles, MPI_COMM_WORLD);
    if (rank == 0)
      write_lammps_data((outputs.directory / "final.data").string(), final_state.box, all,
                        "polydem final configuration");
  }
  print_peak_memory(final_state);
}

}  // namespace

RunSummary run_simulation(const RunConfig& deck, const std::string& restart, bool overwrite) {
  // On several ranks the same checks run on every rank (no rank waits for one that failed).
  const int ranks = ranks_of(MPI_COMM_WORLD);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);

  // 1. Check: everything that can fail on bad input or a bad checkpoint fails here, before any
  // output.
  // A file size limit (ulimit -f) then fails the write with EFBIG, reported like a full disk,
  // instead of killing the process with a core dump.
  std::signal(SIGXFSZ, SIG_IGN);
  CheckedStart checked = check_start(deck, restart, overwrite, rank, ranks);
  const RunConfig& config = checked.config;
  RunStart& start = checked.start;
  const SizeStatistics sizes = checked.sizes;
  const std::shared_ptr<ContactModule> contacts = checked.contacts;
  double automatic = 0.0;
  if (rank == 0) automatic = automatic_timestep(config, start.initial.particles);
  MPI_Bcast(&automatic, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  std::string run_id = checked.identity.run_id;
  broadcast_string(run_id);
  if (checked.run_complete) {
    // Its final.data is there unless the crash came before it: then the normal path below (no
    // stage to run) writes it from the checkpoint; otherwise nothing is touched.
    int have_final = 0;
    if (rank == 0) have_final = std::filesystem::exists(std::filesystem::path(config.output.directory) / "final.data");
    MPI_Bcast(&have_final, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (have_final) {
      if (rank == 0)
        std::printf("restart: the run in %s/ is complete (its final.data is there); nothing written\n",
                    config.output.directory.c_str());
      RunSummary summary;
      summary.output_directory = config.output.directory;
      summary.timestep = start.timestep;
      return summary;
    }
  }

  // 2. Prepare the state.
  const std::filesystem::path out_dir = prepare_output(config, checked, rank, ranks);
  Simulation simulation = make_simulation(config, start);
  contacts->exchange_restored_ghosts(simulation.state());
  // The simulation and the contact module hold the state now: the sample's host copy (rank 0)
  // and the checkpoint's arrays would otherwise stay alive for the whole run.
  start.initial.particles = HostParticles{};
  if (start.checkpoint) start.checkpoint->release_arrays();
#if defined(__GLIBC__)
  malloc_trim(0);  // and the holes the file's reading left in the heap go back to the system
#endif

  // 3. Assemble what outlives a stage.
  const Checkpoint* checkpoint = start.checkpoint ? &*start.checkpoint : nullptr;
  print_sample(checked.sample_size, sizes);
  const RunOutputs outputs = open_outputs(config, out_dir, checkpoint, contacts, run_id, rank);
  install_stop_signal_handlers();

  // 4. Run each stage.
  RunSummary summary;
  summary.output_directory = out_dir.string();
  summary.timestep = start.timestep;
  run_stages(config, checkpoint, sizes, outputs, rank, ranks, automatic, simulation, contacts, summary);
  if (summary.stopped_early) return summary;

  // 5. Finish.
  finish_run(outputs, simulation, *contacts, rank);
  return summary;
}

void check_simulation(const RunConfig& deck, const std::string& restart, bool overwrite) {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  const CheckedStart checked = check_start(deck, restart, overwrite, rank, ranks_of(MPI_COMM_WORLD));
  print_sample(checked.sample_size, checked.sizes);
  if (rank == 0 && !checked.to_remove.empty())
    std::printf("--overwrite would remove %zu output(s) of an earlier run from %s/\n", checked.to_remove.size(),
                checked.config.output.directory.c_str());
  // What the restart would do: a complete run runs no step (run_simulation's first branch).
  if (rank == 0 && checked.run_complete) {
    const bool have_final = std::filesystem::exists(std::filesystem::path(checked.config.output.directory) / "final.data");
    std::printf("the run in %s/ is complete: the restart would run no step%s\n", checked.config.output.directory.c_str(),
                have_final ? " and write nothing" : ", only final.data from the checkpoint");
  }
}

}  // namespace polydem::app
