#include "app/driver.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "io/checkpoint_distribute.hpp"
#include "io/checkpoint_restore.hpp"
#include "io/checkpoint_writer.hpp"
#include "run/rank_reduce.hpp"
#include "comm/distribute.hpp"
#include "run/contact_module.hpp"
#include "analysis/distributions.hpp"
#include "io/hdf5_snapshot.hpp"
#include "io/time_series_file.hpp"
#include "core/fenced_clock.hpp"
#include "app/signals.hpp"
#include "analysis/diagnostics.hpp"
#include "io/dump_output.hpp"
#include "protocol/stress_servo_module.hpp"
#include "protocol/triaxial_module.hpp"
#include "io/lammps_data.hpp"
#include "protocol/sample.hpp"
#include "run/simulation.hpp"
#include "analysis/thermo.hpp"
#include "physics/hertz_mindlin.hpp"

namespace polydem::app {

namespace {

//! The time split of a stage, LAMMPS style: each phase's largest time over the ranks, with the
//! rest ("other": integration, servos, diagnostics, output) from the total. A fixed key=value
//! line that perf/step_bench.sh parses.
void print_time_split(double seconds, const PhaseTimes& before, const PhaseTimes& after, std::int64_t steps,
                      const SimulationState& state) {
  double phases[3] = {after.neighbor - before.neighbor, after.force - before.force, after.comm - before.comm};
  long long particles = static_cast<long long>(state.particles.size());
  MPI_Allreduce(MPI_IN_PLACE, phases, 3, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &seconds, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &particles, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  if (steps <= 0 || seconds <= 0.0) return;
  const double other = std::max(0.0, seconds - phases[0] - phases[1] - phases[2]);
  const double rate = static_cast<double>(particles) * static_cast<double>(steps) / seconds;
  std::printf("  timing: seconds=%.6g steps=%lld particles=%lld particle_steps_per_second=%.6g neighbor=%.6g "
              "force=%.6g comm=%.6g other=%.6g (%.0f/%.0f/%.0f/%.0f %%)\n",
              seconds, static_cast<long long>(steps), particles, rate, phases[0], phases[1], phases[2], other,
              100 * phases[0] / seconds, 100 * phases[1] / seconds, 100 * phases[2] / seconds, 100 * other / seconds);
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
    for (std::size_t i = 0; i < s.particles.size(); ++i)
      for (int frozen : config.sample.frozen_types)
        if (data.type[i] == frozen) s.particles.flags[i] |= particle_flag::frozen;
  } else {
    GeneratedSample g = generate_random_cloud(config.sample, config.material.density);
    s.box = g.box;
    s.particles = std::move(g.particles);
  }
  return s;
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
  if (*config.timestep > automatic)
    std::printf("WARNING: [run] timestep = %.6e s exceeds the automatic (stable) value %.6e s\n",
                *config.timestep, automatic);
  return *config.timestep;
}


}  // namespace

RunSummary run_simulation(const RunConfig& config, const std::string& restart) {
  // Everything that can fail on bad input or a bad checkpoint fails here, before any output.
  // On several ranks the same checks run on every rank (no rank waits for one that failed).
  const int ranks = ranks_of(MPI_COMM_WORLD);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (ranks > 1) {
    const std::string on = " on " + std::to_string(ranks) + " ranks";
    if (config.output.dump_interval > 0)
      throw std::invalid_argument("[output] dump = " + std::to_string(config.output.dump_interval) +
                                  ": text dumps are written by one-rank runs only; use [output] snapshot (parallel "
                                  "HDF5) to run" + on);
  }
  std::optional<Checkpoint> checkpoint;
  InitialState initial;
  double dt = 0.0;
  if (!restart.empty()) {
    // Rank 0 reads the file; on several ranks it deals the state out (distribute_checkpoint).
    // A failure to read is reported on every rank, so that none waits for the others.
    const std::string path = std::filesystem::is_directory(restart) ? latest_checkpoint(restart) : restart;
    std::string why;
    if (rank == 0) {
      try {
        checkpoint = load_checkpoint(path);
      } catch (const std::exception& e) {
        why = e.what();
      }
    }
    int failed = rank == 0 && !checkpoint ? 1 : 0;
    MPI_Bcast(&failed, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (failed) throw std::runtime_error(rank == 0 ? why : "restart: rank 0 could not read " + path);
    if (rank == 0) initial.particles = checkpoint->state.particles.copy_to_host();
    if (ranks > 1) {
      // Every rank learns the box first (the automatic grid depends on it).
      PeriodicBox box = rank == 0 ? checkpoint->state.box : PeriodicBox{};
      MPI_Bcast(&box, static_cast<int>(sizeof(PeriodicBox) / sizeof(double)), MPI_DOUBLE, 0, MPI_COMM_WORLD);
      const comm::Decomposition d(MPI_COMM_WORLD, config.domain.grid, box);
      const Checkpoint* root_copy = rank == 0 ? &*checkpoint : nullptr;
      Checkpoint part = distribute_checkpoint(root_copy, d);
      checkpoint = std::move(part);
    }
    initial.box = checkpoint->state.box;
    dt = checkpoint->state.timestep;
    std::printf("restart from %s at step %lld (dt = %.6e s), written on %d rank(s)%s\n", path.c_str(),
                static_cast<long long>(checkpoint->state.step), dt, checkpoint->ranks,
                checkpoint->has_list() ? "" : ": lists rebuilt from the pair records");
  } else {
    // The sample is made (or read) on rank 0 only and dealt out below.
    if (rank == 0) initial = make_initial_state(config);
    long long count = static_cast<long long>(initial.particles.size());
    MPI_Bcast(&count, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    if (count == 0) throw std::runtime_error("the sample has no particles");
    if (rank == 0) dt = choose_timestep(config, initial.particles);
    MPI_Bcast(&dt, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    MPI_Bcast(&initial.box, static_cast<int>(sizeof(PeriodicBox) / sizeof(double)), MPI_DOUBLE, 0, MPI_COMM_WORLD);
  }
  const comm::Decomposition decomposition(MPI_COMM_WORLD, config.domain.grid, initial.box);
  SizeStatistics sizes;
  if (rank == 0) sizes = size_statistics(initial.particles);
  MPI_Bcast(&sizes, static_cast<int>(sizeof(SizeStatistics) / sizeof(double)), MPI_DOUBLE, 0, MPI_COMM_WORLD);

  // Inputs are valid and the sample exists: only now touch the output directory.
  const std::filesystem::path out_dir(config.output.directory);
  std::filesystem::create_directories(out_dir);
  if (!checkpoint && rank == 0)
    write_lammps_data((out_dir / "initial.data").string(), initial.box, initial.particles,
                      "polydem initial configuration");
  const std::size_t sample_size = initial.particles.size();
  if (ranks > 1) {
    if (!checkpoint) initial.particles = comm::scatter_particles(initial.particles, initial.box, decomposition);
    std::printf("domain: %s over %d ranks\n", decomposition.describe().c_str(), ranks);
  }

  IntegratorSettings integrator;
  integrator.gravity = Vec3{{config.gravity[0], config.gravity[1], config.gravity[2]}};
  SimulationState state;
  if (checkpoint) {
    state = checkpoint->state;
  } else {
    state.box = initial.box;
    state.timestep = dt;
    state.particles.copy_from_host(initial.particles);
  }
  state.comm = MPI_COMM_WORLD;
  Simulation simulation(std::move(state), integrator);

  const double d_min = sizes.d_min;
  ContactSettings contact;
  contact.method = config.neighbor.method;
  contact.levels = config.neighbor.levels;
  contact.halo_levels = config.neighbor.levels;
  contact.level_diameters = config.neighbor.level_diameters;
  contact.skin = config.neighbor.skin * d_min;
  contact.max_overlap_ratio = config.max_overlap;
  contact.check_interval = config.check_interval;
  contact.halo = config.domain.halo == "single" ? comm::HaloMode::single : comm::HaloMode::multi;
  if (checkpoint) {  // the lists must be rebuilt exactly as the interrupted run built them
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
  if (checkpoint) restore_contacts(*checkpoint, *contacts);
  std::shared_ptr<DumpOutput> dump;
  if (config.output.dump_interval > 0)
    dump = std::make_shared<DumpOutput>(out_dir.string(), config.output.dump_interval, config.output.dump_fields,
                                        [contacts](const SimulationState& s) {
                                          return contacts->contact_counts(s);
                                        });

  std::printf("sample: %zu particles, d_min = %.6g m, d50 (by volume) = %.6g m, d_max = %.6g m, "
              "volume-weighted mean d = %.6g m\n",
              sample_size, sizes.d_min, sizes.d50, sizes.d_max, sizes.d_volume_mean);
  const std::string thermo_csv = (out_dir / "thermo.csv").string();
  // Time series and distributions: a fresh run replaces an earlier run's; a restart keeps the
  // rows up to its checkpoint's step (what the interrupted run wrote after it is dropped).
  std::shared_ptr<TimeSeriesFile> series;
  if (rank == 0) {
    series = std::make_shared<TimeSeriesFile>((out_dir / "series.h5").string());
    if (!checkpoint) {
      for (const char* name : {"thermo.csv", "series.h5", "force_distribution.csv", "connectivity.csv"})
        std::filesystem::remove(out_dir / name);
    } else {
      truncate_csv_after_step(thermo_csv, 0, checkpoint->state.step);
      for (const char* name : {"force_distribution.csv", "connectivity.csv"})
        truncate_csv_after_step((out_dir / name).string(), 1, checkpoint->state.step);
      series->adopt_csv(thermo_csv);
    }
  }
  std::shared_ptr<SnapshotWriter> snapshots;
  if (config.output.snapshot_interval > 0 || config.output.snapshot_strain > 0.0)
    snapshots = std::make_shared<SnapshotWriter>(out_dir.string(), MPI_COMM_WORLD,
                                                 checkpoint ? SnapshotWriter::Series::continued
                                                            : SnapshotWriter::Series::fresh);
  auto checkpoints = std::make_shared<CheckpointWriter>(out_dir.string(), config.output.keep_checkpoints,
                                                        MPI_COMM_WORLD);
  install_stop_signal_handlers();
  // A checkpoint written at the end of a stage starts the next one afresh (a series of runs
  // branching from one prepared sample: same checkpoint, other settings for the later stages).
  const bool after_stage = checkpoint && checkpoint->extras.numbers.count("stage_complete") &&
                           checkpoint->extras.numbers.at("stage_complete") != 0.0;
  const std::size_t first_stage =
      checkpoint ? static_cast<std::size_t>(checkpoint->extras.numbers.at("stage")) + (after_stage ? 1 : 0) : 0;
  RunSummary summary;
  summary.output_directory = out_dir.string();
  summary.timestep = dt;
  try {
    for (std::size_t s = first_stage; s < config.stages.size(); ++s) {
      const StageConfig& stage = config.stages[s];
      const bool resuming = checkpoint && s == first_stage && !after_stage;
      const std::int64_t stage_first_step =
          resuming ? static_cast<std::int64_t>(checkpoint->extras.numbers.at("stage_first_step"))
                   : simulation.state().step;
      std::printf("stage %zu/%zu: %s, %lld steps%s\n", s + 1, config.stages.size(), stage.type.c_str(),
                  static_cast<long long>(stage.steps), resuming ? " (resumed)" : "");
      if (stage.friction && !resuming) {
        contacts->set_friction(*stage.friction);
        std::printf("  friction = %g\n", *stage.friction);
      }
      simulation.clear_modules();
      simulation.add_module(contacts);
      std::shared_ptr<IsotropicServo> servo;
      std::shared_ptr<TriaxialLoading> triaxial;
      if (stage.type == "triaxial") {
        TriaxialSettings settings;
        settings.lateral = stage.lateral;
        settings.target_pressure = stage.pressure;
        settings.lateral_stress = stage.lateral_stress;
        settings.target_axial_strain = stage.axial_strain;
        settings.wall_seconds = stage.wall_time;
        settings.relaxation = stage.relaxation;
        settings.density = config.material.density;
        // ε̇1 from the inertial number with the chosen diameter; d̄ is measured now, over the
        // particles with at least 2 contacts.
        const StrainReference now{simulation.state().box.length, simulation.state().box.volume()};
        const Diagnostics start = measure(simulation.state(), *contacts, sizes, now, config.material.density, false);
        const double d = stage.diameter == "dmax" ? sizes.d_max : stage.diameter == "d50" ? sizes.d50 : start.diameter_bar;
        settings.axial_strain_rate = stage.inertial_number * std::sqrt(stage.pressure / config.material.density) / d;
        std::printf("  triaxial (%s): I_%s = %g, d = %.6g m, axial strain rate %.6g 1/s, to eps_1 = %g\n",
                    stage.lateral.c_str(), stage.diameter.c_str(), stage.inertial_number, d,
                    settings.axial_strain_rate, stage.axial_strain);
        triaxial = std::make_shared<TriaxialLoading>(settings, contacts);
        simulation.add_module(triaxial);
      } else if (stage.type == "run") {
        simulation.state().box.strain_rate =
            Vec3{{stage.strain_rate[0], stage.strain_rate[1], stage.strain_rate[2]}};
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
        servo = std::make_shared<IsotropicServo>(settings, contacts);
        simulation.add_module(servo);
      }
      if (dump) simulation.add_module(dump);
      // Strains of the thermo columns from the start of the stage (a resumed stage takes the
      // start's box lengths from the checkpoint, not the box at the restart).
      StrainReference reference{simulation.state().box.length, simulation.state().box.volume()};
      if (resuming && checkpoint->extras.numbers.count("stage_length_z")) {
        PeriodicBox start = simulation.state().box;
        start.length = Vec3{{checkpoint->extras.numbers.at("stage_length_x"), checkpoint->extras.numbers.at("stage_length_y"),
                             checkpoint->extras.numbers.at("stage_length_z")}};
        reference = StrainReference{start.length, start.volume()};
      }
      ThermoColumns columns;
      columns.names = diagnostic_columns();
      columns.names.insert(columns.names.begin(), "stage");
      columns.terminal = {"p", "eta", "eps_v", "solid_fraction", "z_mech", "unbalanced_force", "max_overlap"};
      const double density = config.material.density;
      const bool kinetic = config.output.kinetic_stress;
      columns.values = [contacts, sizes, reference, density, kinetic, s](const SimulationState& st) {
        std::vector<double> v = diagnostic_values(measure(st, *contacts, sizes, reference, density, kinetic));
        v.insert(v.begin(), static_cast<double>(s + 1));
        return v;
      };
      // Every rank computes the (collective) thermo values; rank 0 prints and writes them.
      simulation.add_module(std::make_shared<ThermoOutput>(config.output.thermo_interval,
                                                           rank == 0 ? thermo_csv : std::string(), stage_first_step,
                                                           stage.steps, rank == 0, std::move(columns), series));
      if (triaxial && !config.output.distribution_strains.empty())
        simulation.add_module(std::make_shared<DistributionOutput>(
            out_dir.string(), config.output.distribution_strains, config.output.distribution_bin,
            static_cast<int>(s + 1), contacts,
            [triaxial](const SimulationState& st) { return triaxial->axial_strain(st); }, simulation.state().step));
      if (snapshots) {
        // By steps in every stage; by axial strain in triaxial stages.
        SnapshotOutput::StrainMeasure strain;
        if (triaxial && config.output.snapshot_strain > 0.0)
          strain = [triaxial](const SimulationState& st) { return triaxial->axial_strain(st); };
        if (config.output.snapshot_interval > 0 || strain)
          simulation.add_module(std::make_shared<SnapshotOutput>(snapshots, config.output.snapshot_interval, contacts,
                                                                 strain, config.output.snapshot_strain));
      }
      std::shared_ptr<StepModule> stage_module = triaxial ? std::static_pointer_cast<StepModule>(triaxial)
                                                          : std::static_pointer_cast<StepModule>(servo);
      const auto extras = [s, stage_first_step, stage_module, reference](const SimulationState&) {
        CheckpointExtras e;
        e.numbers["stage"] = static_cast<double>(s);
        e.numbers["stage_first_step"] = static_cast<double>(stage_first_step);
        e.numbers["stage_length_x"] = reference.length[0];
        e.numbers["stage_length_y"] = reference.length[1];
        e.numbers["stage_length_z"] = reference.length[2];
        if (stage_module) stage_module->save_state(e.numbers);
        return e;
      };
      if (config.output.checkpoint_interval > 0)
        simulation.add_module(
            std::make_shared<CheckpointOutput>(checkpoints, config.output.checkpoint_interval, contacts, extras));
      simulation.add_module(std::make_shared<StopOnSignal>(MPI_COMM_WORLD));
      if (resuming) {
        if (stage_module) stage_module->restore_state(checkpoint->extras.numbers);
        simulation.resume();  // no force pass: the checkpoint's forces continue the run bitwise
      } else {
        simulation.setup();
      }
      const std::int64_t remaining = stage.steps - (simulation.state().step - stage_first_step);
      const PhaseTimes before = contacts->phase_times();
      FencedClock stage_clock;
      const std::int64_t taken = simulation.run(remaining);
      print_time_split(stage_clock.lap(), before, contacts->phase_times(), taken, simulation.state());
      summary.steps += taken;
      if (series) series->write();
      const bool out_of_time = triaxial && triaxial->out_of_time();
      if (stop_requested_on_any_rank(MPI_COMM_WORLD) || out_of_time) {
        const std::string why = out_of_time ? "wall-time budget used" : "stopped by " + stop_signal_name();
        const std::string path = checkpoints->write(simulation.state(), *contacts, extras(simulation.state()));
        std::printf("%s: checkpoint %s written at step %lld; continue with --restart %s\n", why.c_str(),
                    path.c_str(), static_cast<long long>(simulation.state().step), out_dir.string().c_str());
        summary.stopped_early = true;
        return summary;
      }
      if (triaxial) {
        const StrainReference ref{simulation.state().box.length, simulation.state().box.volume()};
        const Diagnostics d = measure(simulation.state(), *contacts, sizes, ref, config.material.density, false);
        std::printf("  end of shear after %lld steps%s: eps_1 = %.5f, eta = q/p = %.4f, phi = %.4f, Z_mech = %.3f, "
                    "f_NR = %.3f\n",
                    static_cast<long long>(taken), triaxial->out_of_time() ? " (wall-time budget)" : "",
                    triaxial->axial_strain(simulation.state()), d.eta, d.solid_fraction, d.mechanical_coordination,
                    d.non_rattler_fraction);
        if (stage.lateral == "constant_p")
          std::printf("  servo quality after eps_1 = 0.1 %%: |p - p'|/p' rms %.3e, max %.3e\n", triaxial->quality().rms(),
                      triaxial->quality().max_error);
        simulation.state().box.strain_rate = Vec3{{0.0, 0.0, 0.0}};
      }
      if (servo) {
        const Diagnostics& d = servo->last_check();
        if (servo->converged())
          std::printf("  at equilibrium after %lld steps: p = %.6g Pa, phi = %.4f, Z = %.3f, Z_mech = %.3f, "
                      "unbalanced force %.2e\n",
                      static_cast<long long>(taken), d.p, d.solid_fraction, d.coordination,
                      d.mechanical_coordination, d.unbalanced_force);
        else
          std::printf("  WARNING: no equilibrium within max_steps = %lld (last check: p = %.6g Pa, unbalanced "
                      "force %.2e); going on\n",
                      static_cast<long long>(stage.steps), d.p, d.unbalanced_force);
        simulation.state().box.strain_rate = Vec3{{0.0, 0.0, 0.0}};
      }
      if (config.output.stage_checkpoints) {
        CheckpointExtras e;
        e.numbers["stage"] = static_cast<double>(s);
        e.numbers["stage_first_step"] = static_cast<double>(simulation.state().step);
        e.numbers["stage_complete"] = 1.0;
        const std::string path = checkpoints->write(simulation.state(), *contacts, e);
        std::printf("  end of stage %zu: checkpoint %s (--restart it to run stage %zu on, with other settings "
                    "if wanted)\n",
                    s + 1, path.c_str(), s + 2);
      }
    }
  } catch (const SafetyStop&) {
    if (series) series->write();
    // The state that failed the check is kept for inspection, then the error goes up.
    SimulationState& failed = simulation.state();
    const std::string path = (out_dir / "final.data").string();
    const HostParticles all = comm::gather_particles(failed.particles, MPI_COMM_WORLD);
    if (rank == 0) {
      write_lammps_data(path, failed.box, all, "polydem state at safety stop");
      std::fprintf(stderr, "polydem: state at the stop written to %s\n", path.c_str());
    }
    throw;
  }
  std::printf("neighbor list rebuilds: %lld\n", contacts->rebuilds());

  SimulationState& final_state = simulation.state();
  wrap_positions(final_state.box, final_state.particles.position, final_state.particles.size());
  // By global id, whatever the rank count: runs on different rank counts compare line by line.
  const HostParticles all = comm::gather_particles(final_state.particles, MPI_COMM_WORLD);
  if (rank == 0)
    write_lammps_data((out_dir / "final.data").string(), final_state.box, all, "polydem final configuration");
  return summary;
}

}  // namespace polydem::app
