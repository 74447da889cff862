// The input deck as the driver reads it: the bundled decks validate, and each class of bad
// input in a real deck is rejected with a message naming the file, line, key and allowed range.
#include <gtest/gtest.h>
#include <gmock/gmock.h>

#include <fstream>
#include <sstream>

#include "app/config.hpp"
#include "app/input_reader.hpp"

using namespace polydem::app;
using ::testing::HasSubstr;

namespace {
std::string demo_text() {
  std::ifstream f(std::string(POLYDEM_SOURCE_DIR) + "/inputs/demo.toml");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string error_for(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    auto doc = InputDocument::parse_string(text, "deck.toml");
    for (const auto& o : overrides) doc.apply_override(o);
    read_config(doc);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, DemoDeckReads) {
  auto doc = InputDocument::parse_string(demo_text(), "demo.toml");
  const RunConfig c = read_config(doc);
  EXPECT_DOUBLE_EQ(c.material.shear_modulus, 29e9);
  EXPECT_EQ(c.sample.psd, "log-linear");
  EXPECT_EQ(c.sample.particles, 1000);
  EXPECT_FALSE(c.timestep.has_value());
  ASSERT_EQ(c.stages.size(), 3u);
  EXPECT_EQ(c.stages[0].type, "isotropic");
  EXPECT_EQ(c.stages[2].type, "triaxial");
  EXPECT_DOUBLE_EQ(c.stages[2].inertial_number, 1e-3);
}

TEST(Config, OverridesApply) {
  auto doc = InputDocument::parse_string(demo_text(), "demo.toml");
  doc.apply_override("sample.particles=123");
  doc.apply_override("stage.1.max_steps=7");
  doc.apply_override("run.timestep=1e-9");
  const RunConfig c = read_config(doc);
  EXPECT_EQ(c.sample.particles, 123);
  EXPECT_EQ(c.stages[0].steps, 7);
  EXPECT_DOUBLE_EQ(*c.timestep, 1e-9);
}

TEST(Config, EveryClassOfBadInputIsNamed) {
  const std::string deck = demo_text();
  // unknown key, with suggestion and line
  std::string text = deck;
  text.replace(text.find("poisson_ratio"), 13, "poison_ratio");
  std::string e = error_for(text);
  EXPECT_THAT(e, HasSubstr("deck.toml:"));
  EXPECT_THAT(e, HasSubstr("poison_ratio"));
  EXPECT_THAT(e, HasSubstr("did you mean 'poisson_ratio'"));
  // out of range, names range and units
  e = error_for(deck, {"material.density=-5"});
  EXPECT_THAT(e, HasSubstr("density"));
  EXPECT_THAT(e, HasSubstr("0 < density"));
  // wrong type
  e = error_for(deck, {"sample.particles=\"many\""});
  EXPECT_THAT(e, HasSubstr("particles"));
  EXPECT_THAT(e, HasSubstr("integer"));
  // bad choice
  e = error_for(deck, {"neighbor.method=\"multy\""});
  EXPECT_THAT(e, HasSubstr("multi"));
  // missing required table and key
  text = deck;
  text.replace(text.find("shear_modulus = 29e9"), 20, "");
  e = error_for(text);
  EXPECT_THAT(e, HasSubstr("shear_modulus"));
  EXPECT_THAT(e, HasSubstr("deck.toml"));
  // unknown stage key inside [[stage]]
  e = error_for(deck, {"stage.1.max_step=3"});
  EXPECT_THAT(e, HasSubstr("did you mean 'max_steps'"));
  // mono with size ratio
  e = error_for(deck, {"sample.psd=\"mono\""});
  EXPECT_THAT(e, HasSubstr("size_ratio"));
  // timestep neither "auto" nor a positive number
  e = error_for(deck, {"run.timestep=-1.0"});
  EXPECT_THAT(e, HasSubstr("timestep"));
  // distribution strains: each in [0, 1], ascending
  e = error_for(deck, {"output.distribution_strains=[0.01, 0.005]"});
  EXPECT_THAT(e, HasSubstr("distribution_strains"));
  EXPECT_THAT(e, HasSubstr("ascending"));
  e = error_for(deck, {"output.distribution_strains=[-0.1]"});
  EXPECT_THAT(e, HasSubstr("distribution_strains"));
  e = error_for(deck, {"output.distribution_bin=0"});
  EXPECT_THAT(e, HasSubstr("0 < distribution_bin"));
  EXPECT_EQ(error_for(deck, {"output.distribution_strains=[0.0, 0.01]"}), "");
  // an unknown top-level table
  e = error_for(deck + "\n[outptu]\nthermo = 3\n");
  EXPECT_THAT(e, HasSubstr("did you mean 'output'"));
}

TEST(Config, TangentialUpdateDefaultsToTimeConsistentAndNamesTheChoices) {
  auto doc = InputDocument::parse_string(demo_text(), "demo.toml");
  EXPECT_EQ(read_config(doc).material.tangential_update, "time_consistent");
  doc.apply_override("material.tangential_update=\"lammps2021\"");
  EXPECT_EQ(read_config(doc).material.tangential_update, "lammps2021");
  std::string deck = demo_text();
  deck.replace(deck.find("[material]\n"), 11, "[material]\ntangential_update = \"lammps\"\n");
  const std::string e = error_for(deck);
  EXPECT_THAT(e, HasSubstr("deck.toml"));
  EXPECT_THAT(e, HasSubstr("tangential_update"));
  EXPECT_THAT(e, HasSubstr("time_consistent"));
  EXPECT_THAT(e, HasSubstr("lammps2021"));
}

// Issue 19, item 10: with [sample] file the masses are the file's, so density is optional there
// (the driver takes the file's); without a file it stays required.
TEST(Config, DensityOptionalOnlyWithASampleFile) {
  const std::string from_file =
      "[material]\nshear_modulus = 29e9\n[sample]\nfile = \"x.data\"\n[[stage]]\ntype = \"run\"\nsteps = 1\n";
  auto doc = InputDocument::parse_string(from_file, "deck.toml");
  const RunConfig c = read_config(doc);
  EXPECT_FALSE(c.material.density_given);
  auto with = InputDocument::parse_string(from_file, "deck.toml");
  with.apply_override("material.density=1000");
  const RunConfig d = read_config(with);
  EXPECT_TRUE(d.material.density_given);
  EXPECT_EQ(d.material.density, 1000.0);
  std::string generated = demo_text();
  generated.replace(generated.find("density = 2650.0"), 16, "");
  const std::string e = error_for(generated);
  EXPECT_THAT(e, HasSubstr("missing required key 'density'"));
}

TEST(Config, AVectorComponentOutOfRangeIsNamedByItsAxis) {
  const std::string deck = demo_text();
  std::string e = error_for(deck, {"run.gravity=[0.0, 0.0, -2e4]"});
  EXPECT_THAT(e, HasSubstr("run.gravity (z)"));
  EXPECT_THAT(e, ::testing::Not(HasSubstr("gravity[")));
  e = error_for(deck, {"run.gravity=[2e4, 0.0, 0.0]"});
  EXPECT_THAT(e, HasSubstr("run.gravity (x)"));
}

TEST(Config, SampleFileTakesFrozenAndFixedRotationTypes) {
  std::string deck = demo_text();
  const std::size_t from = deck.find("[sample]"), to = deck.find("[neighbor]");
  deck.replace(from, to - from, "[sample]\nfile = \"in.data\"\nfrozen_types = [3]\nfixed_rotation_types = [1, 2]\n\n");
  auto doc = InputDocument::parse_string(deck, "deck.toml");
  const RunConfig c = read_config(doc);
  EXPECT_EQ(c.sample.frozen_types, std::vector<int>{3});
  EXPECT_EQ(c.sample.fixed_rotation_types, (std::vector<int>{1, 2}));
  deck.replace(deck.find("fixed_rotation_types = [1, 2]"), 29, "fixed_rotation_types = [0]");
  EXPECT_THAT(error_for(deck), HasSubstr("fixed_rotation_types"));
}

// Issue #19: a directory given as the data file is named as such, with its key, before any run.
TEST(Config, ADirectoryAsTheSampleFileSaysSo) {
  const std::string dir = std::string(POLYDEM_SOURCE_DIR) + "/tests";
  std::string text = demo_text();
  text.replace(text.find("[sample]"), 8, "[sample]\nfile = \"" + dir + "\"");
  const std::string e = error_for(text);
  EXPECT_THAT(e, HasSubstr("deck.toml:"));
  EXPECT_THAT(e, HasSubstr("[sample] file"));
  EXPECT_THAT(e, HasSubstr("'" + dir + "' is a directory"));
}
