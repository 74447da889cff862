#include "app/config.hpp"

#include <algorithm>

#include "app/dump_output.hpp"
#include "app/input_reader.hpp"

namespace polydem::app {

namespace {

void read_material(TableReader t, MaterialConfig& m) {
  m.shear_modulus = t.real("shear_modulus", RealRange::open(0.0, 1e13), "Pa");
  m.poisson_ratio = t.real("poisson_ratio", RealRange{-1.0, 0.5, false, false}, m.poisson_ratio);
  m.density = t.real("density", RealRange::open(0.0, 1e6), "kg/m^3");
  m.friction = t.real("friction", RealRange::closed(0.0, 10.0), m.friction);
  m.restitution = t.real("restitution", RealRange{0.0, 1.0, false, true}, m.restitution);
  m.tangential_damping = t.real("tangential_damping", RealRange::closed(0.0, 100.0), m.tangential_damping);
  t.finish();
}

void read_sample(TableReader t, SampleConfig& s) {
  s.file = t.string("file", "");
  if (!s.file.empty()) {
    if (t.has("frozen_types"))
      for (auto type : t.integer_list("frozen_types", IntRange{1, 1000000})) s.frozen_types.push_back(static_cast<int>(type));
    else
      t.declare("frozen_types");
  } else {
    s.psd = t.choice("psd", {"mono", "log-linear", "linear"}, s.psd);
    s.size_ratio = t.real("size_ratio", RealRange{1.0, 1e4, true, true}, s.psd == "mono" ? 1.0 : 5.0);
    s.d_max = t.real("d_max", RealRange::open(0.0, 1e3), "m");
    s.particles = t.integer("particles", IntRange{1, 2'000'000'000});
    s.seed = static_cast<std::uint64_t>(t.integer("seed", IntRange{0, INT64_MAX}, 1));
    s.solid_fraction = t.real("solid_fraction", RealRange{0.0, 0.3, false, true}, s.solid_fraction);
    if (s.psd == "mono" && s.size_ratio != 1.0)
      throw InputError(t.where("size_ratio") + ": [sample] size_ratio must be 1 with psd = \"mono\"");
  }
  t.finish();
}

void read_neighbor(TableReader t, NeighborConfig& n) {
  n.method = t.choice("method", {"multi", "bin", "brute"}, n.method);
  n.levels = static_cast<int>(t.integer("levels", IntRange{0, 16}, n.levels));
  n.skin = t.real("skin", RealRange{0.0, 10.0, false, true}, n.skin);
  t.finish();
}

StageConfig read_stage(TableReader t) {
  StageConfig s;
  s.type = t.choice("type", {"run"});
  s.steps = t.integer("steps", IntRange{0, INT64_MAX / 2});
  s.friction = t.optional_real("friction", RealRange::closed(0.0, 10.0));
  s.strain_rate = t.vec3("strain_rate", RealRange::closed(-1e6, 1e6), s.strain_rate, "1/s");
  t.finish();
  return s;
}

void read_output(TableReader t, OutputConfig& o) {
  o.directory = t.string("directory", o.directory);
  if (o.directory.empty()) throw InputError(t.where("directory") + ": [output] directory must not be empty");
  o.thermo_interval = t.integer("thermo", IntRange{1, INT64_MAX / 2}, o.thermo_interval);
  o.dump_interval = t.integer("dump", IntRange{0, INT64_MAX / 2}, o.dump_interval);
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
  read_material(root.table("material"), config.material);
  read_sample(root.table("sample"), config.sample);
  if (auto neighbor = root.optional_table("neighbor")) read_neighbor(*neighbor, config.neighbor);
  const std::size_t stages = root.array_size("stage");
  if (stages == 0)
    throw InputError(document.filename() + ": at least one [[stage]] is required (type = \"run\", steps = N)");
  for (std::size_t s = 0; s < stages; ++s) config.stages.push_back(read_stage(root.array_table("stage", s)));
  if (auto output = root.optional_table("output")) read_output(*output, config.output);
  root.finish();
  return config;
}

}  // namespace polydem::app
