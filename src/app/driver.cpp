#include "app/driver.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "app/contact_module.hpp"
#include "app/dump_output.hpp"
#include "app/lammps_data.hpp"
#include "app/sample.hpp"
#include "app/simulation.hpp"
#include "app/thermo.hpp"
#include "physics/hertz_mindlin.hpp"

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

double solid_volume(const Particles& p) {
  auto radius = p.radius;
  double volume = 0.0;
  Kokkos::parallel_reduce(
      "polydem::solid_volume", Kokkos::RangePolicy<ExecSpace>(0, p.size()),
      KOKKOS_LAMBDA(const int i, double& v) { v += 4.0 / 3.0 * 3.14159265358979323846 * radius(i) * radius(i) * radius(i); },
      volume);
  return volume;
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

  const double d_min = 2.0 * *std::min_element(initial.particles.radius.begin(), initial.particles.radius.end());
  ContactSettings contact;
  contact.method = config.neighbor.method;
  contact.levels = config.neighbor.levels;
  contact.skin = config.neighbor.skin * d_min;
  contact.max_overlap_ratio = config.max_overlap;
  contact.check_interval = config.check_interval;
  const physics::ElasticMaterial material{config.material.shear_modulus, config.material.poisson_ratio};
  auto contacts = std::make_shared<ContactModule>(
      contact, physics::make_hertz_mindlin_params(material, config.material.restitution,
                                                  config.material.tangential_damping, config.material.friction));
  std::shared_ptr<DumpOutput> dump;
  if (config.output.dump_interval > 0)
    dump = std::make_shared<DumpOutput>(out_dir.string(), config.output.dump_interval, config.output.dump_fields,
                                        [contacts](const SimulationState& s) {
                                          return contacts->forces().contact_counts(s.particles, s.box);
                                        });

  const std::string thermo_csv = (out_dir / "thermo.csv").string();
  std::filesystem::remove(thermo_csv);
  RunSummary summary;
  summary.output_directory = out_dir.string();
  summary.timestep = dt;
  try {
    for (std::size_t s = 0; s < config.stages.size(); ++s) {
      const StageConfig& stage = config.stages[s];
      std::printf("stage %zu/%zu: %s, %lld steps\n", s + 1, config.stages.size(), stage.type.c_str(),
                  static_cast<long long>(stage.steps));
      if (stage.friction) {
        contacts->set_friction(*stage.friction);
        std::printf("  friction = %g\n", *stage.friction);
      }
      simulation.clear_modules();
      simulation.add_module(contacts);
      if (dump) simulation.add_module(dump);
      simulation.state().box.strain_rate =
          Vec3{{stage.strain_rate[0], stage.strain_rate[1], stage.strain_rate[2]}};
      ThermoColumns columns;
      columns.names = {"contacts", "max_overlap", "solid_fraction"};
      columns.values = [contacts](const SimulationState& s) {
        const physics::ContactCheck c = contacts->forces().check(s.particles, s.box);
        return std::vector<double>{static_cast<double>(c.contacts), c.max_overlap_ratio,
                                   solid_volume(s.particles) / s.box.volume()};
      };
      simulation.add_module(std::make_shared<ThermoOutput>(config.output.thermo_interval, thermo_csv,
                                                           simulation.state().step, stage.steps, true,
                                                           std::move(columns)));
      simulation.setup();
      summary.steps += simulation.run(stage.steps);
    }
  } catch (const SafetyStop&) {
    // The state that failed the check is kept for inspection, then the error goes up.
    SimulationState& failed = simulation.state();
    const std::string path = (out_dir / "final.data").string();
    write_lammps_data(path, failed.box, failed.particles.copy_to_host(), "polydem state at safety stop");
    std::fprintf(stderr, "polydem: state at the stop written to %s\n", path.c_str());
    throw;
  }
  std::printf("neighbor list rebuilds: %lld\n", contacts->rebuilds());

  SimulationState& final_state = simulation.state();
  wrap_positions(final_state.box, final_state.particles.position, final_state.particles.size());
  write_lammps_data((out_dir / "final.data").string(), final_state.box, final_state.particles.copy_to_host(),
                    "polydem final configuration");
  return summary;
}

}  // namespace polydem::app
