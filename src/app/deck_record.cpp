#include "app/deck_record.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <set>

#include "app/run_directory.hpp"

namespace polydem::app {

namespace {

//! The shortest of %.15g, %.16g, %.17g that reads back as x: exact, and 0.3 rather than 0.29999999999999999.
std::string real(double x) {
  char buf[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}
template <class List>
std::string list(const List& values) {
  std::string s = "[";
  for (const auto& v : values) s += (s.size() > 1 ? ", " : "") + real(static_cast<double>(v));
  return s + "]";
}
std::string strings(const std::vector<std::string>& values) {
  std::string s = "[";
  for (const auto& v : values) s += (s.size() > 1 ? ", \"" : "\"") + v + "\"";
  return s + "]";
}
std::string boolean(bool b) { return b ? "true" : "false"; }
std::string quoted(const std::string& s) { return "\"" + s + "\""; }

enum class Verdict { applied, ignored, refused };
struct Judgement {
  Verdict verdict;
  std::string why;
};

//! What a restart does with a deck key whose value differs from the checkpoint's run.
Judgement judge(const std::string& key, const CheckpointPosition& at) {
  if (key.rfind("sample.", 0) == 0)
    return {Verdict::refused, "the particles are the checkpoint's; another sample is a fresh run"};
  if (key.rfind("neighbor.", 0) == 0)
    return {Verdict::ignored, "the checkpoint's search (method, levels, skin) continues, so that the lists are "
                              "rebuilt as the interrupted run built them"};
  if (key == "material.friction")
    return {Verdict::ignored, "the checkpoint's friction " + real(at.friction) +
                                  " continues; a [[stage]] friction changes it from that stage on"};
  if (key == "material.density")
    return {Verdict::applied, "to the inertial numbers of the servo and triaxial stages only; the masses are the "
                              "checkpoint's"};
  if (key.rfind("stage.", 0) == 0) {
    const std::size_t n = std::stoul(key.substr(6)) - 1;
    const std::string field = key.substr(key.find('.', 6) + 1);
    if (n < at.stage || (n == at.stage && at.stage_complete))
      return {Verdict::ignored, "stage " + std::to_string(n + 1) + " ended before the checkpoint"};
    if (n == at.stage && field == "type")
      return {Verdict::refused, "the checkpoint was written in the middle of stage " + std::to_string(n + 1) +
                                    ", whose state is that of its type"};
    if (n == at.stage && field == "friction")
      return {Verdict::ignored, "a stage's friction is set at its start; the checkpoint's " + real(at.friction) +
                                    " continues"};
  }
  return {Verdict::applied, ""};
}

const char* verdict_name(Verdict v) {
  return v == Verdict::applied ? "applied" : v == Verdict::ignored ? "ignored" : "refused";
}

}  // namespace

std::vector<DeckValue> deck_values(const RunConfig& c) {
  std::vector<DeckValue> v;
  const auto add = [&v](const std::string& key, const std::string& value) { v.push_back({key, value}); };
  add("run.timestep", c.timestep ? real(*c.timestep) : quoted("auto"));
  add("run.gravity", list(c.gravity));
  add("run.max_overlap", real(c.max_overlap));
  add("run.check_interval", std::to_string(c.check_interval));
  const MaterialConfig& m = c.material;
  add("material.shear_modulus", real(m.shear_modulus));
  add("material.poisson_ratio", real(m.poisson_ratio));
  add("material.density", m.density_given ? real(m.density) : quoted("from the sample file"));
  add("material.friction", real(m.friction));
  add("material.restitution", real(m.restitution));
  add("material.tangential_damping", real(m.tangential_damping));
  add("material.tangential_update", quoted(m.tangential_update));
  const SampleConfig& s = c.sample;
  if (!s.file.empty()) {
    add("sample.file", quoted(s.file));
    add("sample.frozen_types", list(s.frozen_types));
  } else {
    add("sample.psd", quoted(s.psd));
    if (s.psd == "curve") {
      add("sample.grading_diameters", list(s.grading_diameter));
      add("sample.grading_passing", list(s.grading_passing));
    } else {
      add("sample.size_ratio", real(s.size_ratio));
      add("sample.d_max", real(s.d_max));
    }
    add("sample.particles", std::to_string(s.particles));
    add("sample.seed", std::to_string(s.seed));
    add("sample.solid_fraction", real(s.solid_fraction));
  }
  add("neighbor.method", quoted(c.neighbor.method));
  add("neighbor.levels", std::to_string(c.neighbor.levels));
  add("neighbor.level_diameters", list(c.neighbor.level_diameters));
  add("neighbor.skin", real(c.neighbor.skin));
  add("domain.grid", list(c.domain.grid));
  add("domain.halo", quoted(c.domain.halo));
  add("domain.gpu_aware", boolean(c.domain.gpu_aware));
  add("stages", std::to_string(c.stages.size()));
  for (std::size_t n = 0; n < c.stages.size(); ++n) {
    const StageConfig& t = c.stages[n];
    const std::string p = "stage." + std::to_string(n + 1) + ".";
    add(p + "type", quoted(t.type));
    add(p + "friction", t.friction ? real(*t.friction) : quoted("none"));
    if (t.type == "run") {
      add(p + "steps", std::to_string(t.steps));
      add(p + "strain_rate", list(t.strain_rate));
    } else if (t.type == "triaxial") {
      add(p + "max_steps", std::to_string(t.steps));
      add(p + "pressure", real(t.pressure));
      add(p + "inertial_number", real(t.inertial_number));
      add(p + "diameter", quoted(t.diameter));
      add(p + "lateral", quoted(t.lateral));
      add(p + "lateral_stress", real(t.lateral_stress));
      add(p + "axial_strain", real(t.axial_strain));
      add(p + "wall_time", real(t.wall_time));
      add(p + "relaxation", real(t.relaxation));
      add(p + "control_interval", std::to_string(t.control_interval));
    } else {
      add(p + "max_steps", std::to_string(t.steps));
      add(p + "pressure", real(t.pressure));
      add(p + "tolerance", real(t.tolerance));
      add(p + "unbalanced_force", real(t.unbalanced_force));
      add(p + "kinetic_energy", real(t.kinetic_energy));
      add(p + "max_inertial_number", real(t.max_inertial_number));
      add(p + "settle_inertial_number", real(t.settle_inertial_number));
      add(p + "relaxation", real(t.relaxation));
    }
  }
  const OutputConfig& o = c.output;
  add("output.directory", quoted(o.directory));
  add("output.thermo", std::to_string(o.thermo_interval));
  add("output.dump", std::to_string(o.dump_interval));
  add("output.dump_fields", strings(o.dump_fields));
  add("output.kinetic_stress", boolean(o.kinetic_stress));
  add("output.snapshot", std::to_string(o.snapshot_interval));
  add("output.snapshot_strain", real(o.snapshot_strain));
  add("output.checkpoint", std::to_string(o.checkpoint_interval));
  add("output.keep_checkpoints", std::to_string(o.keep_checkpoints));
  add("output.stage_checkpoints", boolean(o.stage_checkpoints));
  add("output.distribution_strains", list(o.distribution_strains));
  add("output.distribution_bin", real(o.distribution_bin));
  return v;
}

std::string deck_hash(const RunConfig& config) {
  std::string all;
  for (const DeckValue& d : deck_values(config)) {
    if (d.key == "output.directory") continue;  // the same deck into another directory
    all += d.key + " = " + d.value + "\n";
  }
  return fnv1a_hex(all.data(), all.size());
}

void record_deck(const RunConfig& config, std::map<std::string, std::string>& out) {
  for (const DeckValue& d : deck_values(config)) out[kDeckPrefix + d.key] = d.value;
}

DeckReview review_restart_deck(const RunConfig& config, const std::map<std::string, std::string>& recorded,
                               const CheckpointPosition& at) {
  DeckReview r;
  const auto line = [&r](const std::string& key, const std::string& was, const std::string& now, Verdict v,
                         const std::string& why) {
    std::string text = key + ": checkpoint's run " + was + ", deck " + now + ": " + verdict_name(v);
    if (!why.empty()) text += " (" + why + ")";
    r.lines.push_back(text);
    if (v == Verdict::refused) r.refused.push_back(text);
  };

  // Checks that need no record (older checkpoints too).
  const std::size_t needed = at.stage + (at.stage_complete ? 2 : 1);
  // The stage count of the run that wrote the checkpoint (0: not recorded, an earlier polydem).
  std::size_t recorded_stages = 0;
  for (const auto& [k, v] : recorded)
    if (k.rfind(std::string(kDeckPrefix) + "stage.", 0) == 0)
      recorded_stages = std::max<std::size_t>(
          recorded_stages, std::strtoul(k.c_str() + std::string(kDeckPrefix).size() + 6, nullptr, 10));
  if (at.stage_complete && config.stages.size() == at.stage + 1 && recorded_stages == config.stages.size()) {
    // Not a deck that asks for less than the checkpoint holds: the run is over. A job restarted
    // after a crash in its last moments (after the checkpoint, before the exit) ends here.
    r.run_complete = true;
    r.lines.push_back("stages: the checkpoint is at the end of stage " + std::to_string(at.stage + 1) +
                      ", the last of its run and of the deck: nothing left to run (a deck with more stages goes "
                      "on from here)");
  } else if (config.stages.size() < needed) {
    const std::string text =
        "stages: the checkpoint was written " + std::string(at.stage_complete ? "at the end" : "in the middle") +
        " of stage " + std::to_string(at.stage + 1) + ", the deck has " + std::to_string(config.stages.size()) +
        " [[stage]] table(s): refused (" +
        (at.stage_complete && config.stages.size() == at.stage + 1
             ? std::string("the deck has no stage after the checkpoint's: nothing to run")
             : "a restart needs at least " + std::to_string(needed) + "; the deck's stages are numbered as in the "
               "run that wrote the checkpoint") +
        ")";
    r.lines.push_back(text);
    r.refused.push_back(text);
  }
  if (config.timestep && *config.timestep != at.timestep)
    line("run.timestep", real(at.timestep) + " s", real(*config.timestep) + " s", Verdict::refused,
         "a restart continues at its checkpoint's time step; set [run] timestep = " + real(at.timestep) +
             " or \"auto\"");

  bool any_recorded = false;
  for (const auto& [k, v] : recorded)
    if (k.rfind(kDeckPrefix, 0) == 0) any_recorded = true;
  if (!any_recorded) {
    if (config.sample.file.empty() && config.sample.particles != at.particles)
      line("sample.particles", std::to_string(at.particles), std::to_string(config.sample.particles),
           Verdict::refused, "the particles are the checkpoint's; another sample is a fresh run");
    r.lines.push_back("the checkpoint records no deck values (written by an earlier polydem): the comparison with "
                      "the deck is not possible for run.*, material.*, sample.*, neighbor.*, domain.*, stage.N.* "
                      "and output.* (checked: the stage count, an explicit time step" +
                      std::string(config.sample.file.empty() ? ", the particle count" : "") + ")");
    return r;
  }

  const std::vector<DeckValue> now = deck_values(config);
  std::set<std::string> keys;
  std::map<std::string, std::string> deck;
  for (const DeckValue& d : now) {
    keys.insert(d.key);
    deck[d.key] = d.value;
  }
  std::vector<std::string> order;
  for (const DeckValue& d : now) order.push_back(d.key);
  for (const auto& [k, v] : recorded)
    if (k.rfind(kDeckPrefix, 0) == 0 && !keys.count(k.substr(5))) order.push_back(k.substr(5));
  for (const std::string& key : order) {
    const auto was = recorded.find(kDeckPrefix + key);
    const auto is = deck.find(key);
    const std::string before = was == recorded.end() ? "(not set)" : was->second;
    const std::string after = is == deck.end() ? "(not set)" : is->second;
    if (before == after || key == "output.directory") continue;  // the directory: checked by its run id
    if (key == "run.timestep") {
      if (!config.timestep)
        line(key, before, after, Verdict::ignored,
             "a restart continues at its checkpoint's time step " + real(at.timestep) + " s");
      continue;  // an explicit value: refused above unless it is the checkpoint's
    }
    if (key == "stages") {
      if (config.stages.size() >= needed) line(key, before, after, Verdict::applied, "");
      continue;
    }
    const Judgement j = judge(key, at);
    line(key, before, after, j.verdict, j.why);
  }
  return r;
}

}  // namespace polydem::app
