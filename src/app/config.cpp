#include "app/config.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include "io/dump_output.hpp"
#include "app/input_reader.hpp"
#include "protocol/sample.hpp"

namespace polydem::app {

namespace {

//! `masses_from_file`: [sample] file gives every particle's mass, so density is optional.
void read_material(TableReader t, MaterialConfig& m, bool masses_from_file) {
  m.shear_modulus = t.real("shear_modulus", RealRange::open(0.0, 1e13), "Pa");
  m.poisson_ratio = t.real("poisson_ratio", RealRange{-1.0, 0.5, false, false}, m.poisson_ratio);
  if (masses_from_file) {
    const std::optional<double> density = t.optional_real("density", RealRange::open(0.0, 1e6), "kg/m^3");
    m.density_given = density.has_value();
    if (density) m.density = *density;
  } else {
    m.density = t.real("density", RealRange::open(0.0, 1e6), "kg/m^3");
  }
  m.friction = t.real("friction", RealRange::closed(0.0, 10.0), m.friction);
  m.restitution = t.real("restitution", RealRange{0.0, 1.0, false, true}, m.restitution);
  m.tangential_damping = t.real("tangential_damping", RealRange::closed(0.0, 100.0), m.tangential_damping);
  m.tangential_update = t.choice("tangential_update", {"time_consistent", "lammps2021"}, m.tangential_update);
  t.finish();
}

void read_sample(TableReader t, SampleConfig& s) {
  s.file = t.string("file", "");
  std::error_code ec;
  if (!s.file.empty() && std::filesystem::is_directory(s.file, ec))
    throw InputError(t.where("file") + ": [sample] file = '" + s.file + "' is a directory, not a LAMMPS data file");
  if (!s.file.empty()) {
    if (t.has("frozen_types"))
      for (auto type : t.integer_list("frozen_types", IntRange{1, 1000000})) s.frozen_types.push_back(static_cast<int>(type));
    else
      t.declare("frozen_types");
    if (t.has("fixed_rotation_types"))
      for (auto type : t.integer_list("fixed_rotation_types", IntRange{1, 1000000}))
        s.fixed_rotation_types.push_back(static_cast<int>(type));
    else
      t.declare("fixed_rotation_types");
  } else {
    s.psd = t.choice("psd", {"mono", "log-linear", "linear", "curve"}, s.psd);
    if (s.psd == "curve") {
      // A grading curve, given inline (two lists) or as a file of "diameter passing" rows.
      GradingCurve curve;
      if (t.has("grading_file")) {
        const std::string path = t.string("grading_file");
        try {
          curve = read_grading_curve(path);
        } catch (const std::runtime_error& e) {
          throw InputError(t.where("grading_file") + ": [sample] grading_file: " + e.what());
        }
        t.declare("grading_diameters");
        t.declare("grading_passing");
      } else {
        curve.diameter = t.real_list("grading_diameters", RealRange::open(0.0, 1e3), "m");
        curve.passing = t.real_list("grading_passing", RealRange::closed(0.0, 1.0));
        t.declare("grading_file");
        try {
          check_grading_curve(curve);
        } catch (const std::invalid_argument& e) {
          throw InputError(t.where("grading_passing") + ": [sample] " + e.what());
        }
      }
      s.grading_diameter = curve.diameter;
      s.grading_passing = curve.passing;
      s.d_max = curve.diameter.back();
      s.size_ratio = curve.diameter.back() / curve.diameter.front();
    } else {
      s.size_ratio = t.real("size_ratio", RealRange{1.0, 1e4, true, true}, s.psd == "mono" ? 1.0 : 5.0);
      s.d_max = t.real("d_max", RealRange::open(0.0, 1e3), "m");
    }
    s.particles = t.integer("particles", IntRange{1, 2'000'000'000});
    s.seed = static_cast<std::uint64_t>(t.integer("seed", IntRange{0, INT64_MAX}, 1));
    s.solid_fraction = t.real("solid_fraction", RealRange{0.0, 0.3, false, true}, s.solid_fraction);
    if (s.psd == "mono" && s.size_ratio != 1.0)
      throw InputError(t.where("size_ratio") + ": [sample] size_ratio must be 1 with psd = \"mono\"");
  }
  t.finish();
}

void read_domain(TableReader t, DomainConfig& d) {
  if (t.has("grid")) {
    const std::vector<double> grid = t.real_list("grid", RealRange::closed(0.0, 1e6));
    bool integers = grid.size() == 3;
    for (double g : grid) integers = integers && g == std::floor(g);
    const bool all_zero = integers && grid[0] == 0 && grid[1] == 0 && grid[2] == 0;
    const bool all_positive = integers && grid[0] >= 1 && grid[1] >= 1 && grid[2] >= 1;
    if (!all_zero && !all_positive)
      throw InputError(t.where("grid") + ": [domain] grid must be three whole numbers >= 1 (px, py, pz with "
                       "px * py * pz = the rank count), or [0, 0, 0] for the automatic choice");
    for (int k = 0; k < 3; ++k) d.grid[static_cast<std::size_t>(k)] = static_cast<int>(grid[static_cast<std::size_t>(k)]);
  } else {
    t.declare("grid");
  }
  d.halo = t.choice("halo", {"multi", "single"}, d.halo);
  d.gpu_aware = t.boolean("gpu_aware", d.gpu_aware);
  t.finish();
}

void read_neighbor(TableReader t, NeighborConfig& n) {
  n.method = t.choice("method", {"multi", "bin", "brute"}, n.method);
  n.levels = static_cast<int>(t.integer("levels", IntRange{0, 16}, n.levels));
  if (t.has("level_diameters")) {
    n.level_diameters = t.real_list("level_diameters", RealRange::open(0.0, 1e3), "m");
    if (!std::is_sorted(n.level_diameters.begin(), n.level_diameters.end()) || n.level_diameters.size() > 15)
      throw InputError(t.where("level_diameters") + ": [neighbor] level_diameters must be ascending, at most 15 values");
  } else {
    t.declare("level_diameters");
  }
  n.skin = t.real("skin", RealRange{0.0, 10.0, false, true}, n.skin);
  t.finish();
}

StageConfig read_stage(TableReader t) {
  StageConfig s;
  s.type = t.choice("type", {"run", "isotropic", "equilibrate", "triaxial"});
  s.friction = t.optional_real("friction", RealRange::closed(0.0, 10.0));
  if (s.type == "run") {
    s.steps = t.integer("steps", IntRange{0, INT64_MAX / 2});
    s.strain_rate = t.vec3("strain_rate", RealRange::closed(-1e6, 1e6), s.strain_rate, "1/s");
  } else if (s.type == "triaxial") {
    s.steps = t.integer("max_steps", IntRange{1, INT64_MAX / 2});
    s.pressure = t.real("pressure", RealRange::open(0.0, 1e10), "Pa");
    s.inertial_number = t.real("inertial_number", RealRange::open(0.0, 10.0));
    s.diameter = t.choice("diameter", {"dmax", "d50", "dbar"}, s.diameter);
    s.lateral = t.choice("lateral", {"constant_p", "constant_lateral", "constant_volume"}, s.lateral);
    s.lateral_stress = t.real("lateral_stress", RealRange::open(0.0, 1e10), s.pressure, "Pa");
    s.axial_strain = t.real("axial_strain", RealRange{0.0, 1.0, false, true}, s.axial_strain);
    s.wall_time = t.real("wall_time", RealRange::closed(0.0, 1e9), s.wall_time, "s");
    // The lateral servo must follow the shear: a tighter time constant than for compression
    // (measured: 1 wave crossing holds p within 1 % rms at I = 5e-3, 5 crossings give 8 %).
    s.relaxation = t.real("relaxation", RealRange::closed(0.2, 1e4), 1.0);
    s.control_interval = t.integer("control_interval", IntRange{0, 1000000}, s.control_interval);
  } else {
    s.steps = t.integer("max_steps", IntRange{1, INT64_MAX / 2});
    s.pressure = t.real("pressure", RealRange::open(0.0, 1e10), "Pa");
    s.tolerance = t.real("tolerance", RealRange::open(0.0, 1.0), s.tolerance);
    s.unbalanced_force = t.real("unbalanced_force", RealRange::open(0.0, 1.0), s.unbalanced_force);
    s.kinetic_energy = t.real("kinetic_energy", RealRange::open(0.0, 1.0), s.kinetic_energy);
    s.max_inertial_number = t.real("max_inertial_number", RealRange{0.0, 1.0, false, true}, s.max_inertial_number);
    s.settle_inertial_number =
        t.real("settle_inertial_number", RealRange{0.0, 1.0, false, true}, s.settle_inertial_number);
    s.relaxation = t.real("relaxation", RealRange::closed(0.5, 1e4), s.relaxation);
  }
  t.finish();
  return s;
}

void read_output(TableReader t, OutputConfig& o) {
  o.directory = t.string("directory", o.directory);
  if (o.directory.empty()) throw InputError(t.where("directory") + ": [output] directory must not be empty");
  o.thermo_interval = t.integer("thermo", IntRange{1, INT64_MAX / 2}, o.thermo_interval);
  o.dump_interval = t.integer("dump", IntRange{0, INT64_MAX / 2}, o.dump_interval);
  o.kinetic_stress = t.boolean("kinetic_stress", o.kinetic_stress);
  o.snapshot_interval = t.integer("snapshot", IntRange{0, INT64_MAX / 2}, o.snapshot_interval);
  o.snapshot_strain = t.real("snapshot_strain", RealRange::closed(0.0, 1.0), o.snapshot_strain);
  o.checkpoint_interval = t.integer("checkpoint", IntRange{0, INT64_MAX / 2}, o.checkpoint_interval);
  o.keep_checkpoints = static_cast<int>(t.integer("keep_checkpoints", IntRange{1, 1000}, o.keep_checkpoints));
  o.stage_checkpoints = t.boolean("stage_checkpoints", o.stage_checkpoints);
  if (t.has("distribution_strains")) {
    o.distribution_strains = t.real_list("distribution_strains", RealRange::closed(0.0, 1.0));
    if (!std::is_sorted(o.distribution_strains.begin(), o.distribution_strains.end()))
      throw InputError(t.where("distribution_strains") + ": [output] distribution_strains must be ascending");
  } else {
    t.declare("distribution_strains");
  }
  o.distribution_bin = t.real("distribution_bin", RealRange{0.0, 10.0, false, true}, o.distribution_bin);
  if (t.has("dump_fields")) o.dump_fields = t.choice_list("dump_fields", dump_field_names());
  else t.declare("dump_fields");
  t.finish();
}

}  // namespace

RunConfig read_config(InputDocument& document) {
  RunConfig config;
  config.input_file = document.filename();
  TableReader root = document.root();

  if (auto run = root.optional_table("run")) {
    config.timestep = run->real_or_auto("timestep", RealRange::open(0.0, 1.0), "s");
    config.gravity = run->vec3("gravity", RealRange::closed(-1e4, 1e4), config.gravity, "m/s^2");
    config.max_overlap = run->real("max_overlap", RealRange{0.0, 1.0, false, true}, config.max_overlap);
    config.check_interval = run->integer("check_interval", IntRange{1, INT64_MAX / 2}, config.check_interval);
    run->finish();
  }
  TableReader sample = root.table("sample");
  read_material(root.table("material"), config.material, sample.has("file"));
  read_sample(sample, config.sample);
  if (auto neighbor = root.optional_table("neighbor")) read_neighbor(*neighbor, config.neighbor);
  if (auto domain = root.optional_table("domain")) read_domain(*domain, config.domain);
  const std::size_t stages = root.array_size("stage");
  if (stages == 0)
    throw InputError(document.filename() + ": at least one [[stage]] is required (type = \"run\", steps = N)");
  for (std::size_t s = 0; s < stages; ++s) config.stages.push_back(read_stage(root.array_table("stage", s)));
  if (auto output = root.optional_table("output")) read_output(*output, config.output);
  root.finish();
  return config;
}

}  // namespace polydem::app
