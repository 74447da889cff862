#include "app/driver.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "app/lammps_data.hpp"
#include "app/sample.hpp"
#include "app/simulation.hpp"
#include "app/thermo.hpp"
#include "physics/material.hpp"

namespace polydem::app {

namespace {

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

RunSummary run_simulation(const RunConfig& config) {
  InitialState initial = make_initial_state(config);
  if (initial.particles.size() == 0) throw std::runtime_error("the sample has no particles");
  const double dt = choose_timestep(config, initial.particles);

  // Inputs are valid and the sample exists: only now touch the output directory.
  const std::filesystem::path out_dir(config.output.directory);
  std::filesystem::create_directories(out_dir);
  write_lammps_data((out_dir / "initial.data").string(), initial.box, initial.particles,
                    "polydem initial configuration");

  SimulationState state;
  state.box = initial.box;
  state.timestep = dt;
  state.particles.copy_from_host(initial.particles);
  IntegratorSettings integrator;
  integrator.gravity = Vec3{{config.gravity[0], config.gravity[1], config.gravity[2]}};
  Simulation simulation(std::move(state), integrator);

  const std::string thermo_csv = (out_dir / "thermo.csv").string();
  std::filesystem::remove(thermo_csv);
  RunSummary summary;
  summary.output_directory = out_dir.string();
  summary.timestep = dt;
  for (std::size_t s = 0; s < config.stages.size(); ++s) {
    const StageConfig& stage = config.stages[s];
    std::printf("stage %zu/%zu: %s, %lld steps\n", s + 1, config.stages.size(), stage.type.c_str(),
                static_cast<long long>(stage.steps));
    simulation.clear_modules();
    simulation.add_module(std::make_unique<ThermoOutput>(config.output.thermo_interval, thermo_csv,
                                                         simulation.state().step, stage.steps, true));
    simulation.setup();
    summary.steps += simulation.run(stage.steps);
  }

  SimulationState& final_state = simulation.state();
  wrap_positions(final_state.box, final_state.particles.position, final_state.particles.size());
  write_lammps_data((out_dir / "final.data").string(), final_state.box, final_state.particles.copy_to_host(),
                    "polydem final configuration");
  return summary;
}

}  // namespace polydem::app
