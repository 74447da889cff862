// The strict input layer: every class of bad input must produce a message that tells the user
// where (file:line:col or --set), what (table and key) and what would have been accepted.
#include "app/input_reader.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

using namespace polydem::app;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

namespace {

InputDocument doc(const std::string& text) { return InputDocument::parse_string(text, "cfg.toml"); }

// Runs f, which must throw InputError, and returns the message.
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected InputError";
  return "";
}

const char* kMaterial =
    "[material]\n"
    "shear_modulus = 1e9\n"
    "friction = 0.5\n"
    "density = 2500\n";

// A reader of [material] as the application would write it: the code is the schema.
void read_material(TableReader m) {
  m.real("shear_modulus", RealRange::positive(), "Pa");
  m.real("friction", RealRange::closed(0, 10));
  m.real("density", RealRange::positive(), "kg/m^3");
  m.real("restitution", RealRange::open_closed(0, 1), 0.9);
  m.finish();
}

}  // namespace

TEST(InputReader, SyntaxErrorNamesFileAndLine) {
  const auto msg = error_of([] { doc("a = 1\nb = = 2\n"); });
  EXPECT_THAT(msg, StartsWith("cfg.toml:2:"));
  EXPECT_THAT(msg, HasSubstr("TOML syntax error"));
}

TEST(InputReader, MissingFile) {
  const auto msg = error_of([] { InputDocument::parse_file("/nonexistent/run.toml"); });
  EXPECT_EQ(msg, "cannot open input file '/nonexistent/run.toml'");
}

TEST(InputReader, UnknownKeySuggestsNearest) {
  auto d = doc("[material]\nshear_modulus = 1e9\nsheer_modulus = 2e9\nfriction = 0.3\ndensity = 1\n");
  const auto msg = error_of([&] { read_material(d.root().table("material")); });
  EXPECT_EQ(msg, "cfg.toml:3:1: unknown key 'sheer_modulus' in [material]; did you mean 'shear_modulus'?");
}

TEST(InputReader, UnknownKeyFarFromAllListsValidKeys) {
  auto d = doc(std::string(kMaterial) + "colour = \"red\"\n");
  const auto msg = error_of([&] { read_material(d.root().table("material")); });
  EXPECT_THAT(msg, AllOf(StartsWith("cfg.toml:5:1: unknown key 'colour' in [material]"),
                         HasSubstr("valid keys are 'shear_modulus', 'friction', 'density', 'restitution'"),
                         Not(HasSubstr("did you mean"))));
}

TEST(InputReader, AllUnknownKeysReportedInFileOrder) {
  auto d = doc("zz_extra = 1\naa_extra = 2\n[material]\nfriction = 0.3\n");
  auto r = d.root();
  r.optional_table("material");
  const auto msg = error_of([&] { r.finish(); });
  EXPECT_EQ(msg,
            "cfg.toml:1:1: unknown key 'zz_extra' at the top level; valid keys are 'material'\n"
            "cfg.toml:2:1: unknown key 'aa_extra' at the top level; valid keys are 'material'");
}

TEST(InputReader, UnknownTopLevelTable) {
  auto d = doc("[materail]\nfriction = 0.3\n");
  auto r = d.root();
  EXPECT_FALSE(r.optional_table("material").has_value());
  r.optional_table("sample");
  const auto msg = error_of([&] { r.finish(); });
  EXPECT_EQ(msg, "cfg.toml:1:2: unknown key 'materail' at the top level; did you mean 'material'?");
}

TEST(InputReader, MissingRequiredKey) {
  auto d = doc("[material]\nshear_modulus = 1e9\nfriction = 0.3\n");
  const auto msg = error_of([&] { read_material(d.root().table("material")); });
  EXPECT_THAT(msg, AllOf(StartsWith("cfg.toml:"), HasSubstr("missing required key 'density' in [material]"),
                         HasSubstr("expected real, allowed 0 < density (in kg/m^3)")));
}

TEST(InputReader, MissingRequiredTableAndRootKey) {
  auto d = doc("x = 1\n");
  EXPECT_THAT(error_of([&] { d.root().table("material"); }),
              AllOf(StartsWith("cfg.toml: missing required key 'material' at the top level"),
                    HasSubstr("expected table [material]")));
  EXPECT_THAT(error_of([&] { d.root().integer("steps", IntRange::positive()); }),
              HasSubstr("missing required key 'steps' at the top level (expected integer, allowed 1 <= steps)"));
  EXPECT_THAT(error_of([&] { d.root().string("name"); }), HasSubstr("(expected string)"));
}

TEST(InputReader, WrongTypeNamesExpectedActualAndValue) {
  auto d = doc("[material]\nfriction = \"high\"\nflag = 1\nmodel = 3\nsteps = true\n");
  auto m = d.root().table("material");
  EXPECT_EQ(error_of([&] { m.real("friction", RealRange::non_negative()); }),
            "cfg.toml:2:12: material.friction: expected real, got string \"high\"");
  EXPECT_THAT(error_of([&] { m.boolean("flag", false); }),
              HasSubstr("material.flag: expected boolean, got integer 1"));
  EXPECT_THAT(error_of([&] { m.choice("model", {"hooke", "hertz"}); }),
              HasSubstr("expected one of \"hooke\", \"hertz\", got integer 3"));
  EXPECT_THAT(error_of([&] { m.integer("steps", IntRange::positive()); }),
              AllOf(StartsWith("cfg.toml:5:"), HasSubstr("expected integer, got boolean true")));
  EXPECT_THAT(error_of([&] { m.table("friction"); }), HasSubstr("expected table, got string"));
}

TEST(InputReader, OutOfRangeBothSidesAndBounds) {
  auto d = doc("[material]\nshear_modulus = -5\nfriction = 11\nlow = -0.5\nzero = 0\nten = 10\n");
  auto m = d.root().table("material");
  EXPECT_EQ(error_of([&] { m.real("shear_modulus", RealRange::positive(), "Pa"); }),
            "cfg.toml:2:17: material.shear_modulus = -5 is out of range; allowed 0 < shear_modulus (in Pa)");
  EXPECT_EQ(error_of([&] { m.real("friction", RealRange::closed(0, 10)); }),
            "cfg.toml:3:12: material.friction = 11 is out of range; allowed 0 <= friction <= 10");
  EXPECT_THAT(error_of([&] { m.real("low", RealRange::closed(0, 10)); }),
              AllOf(StartsWith("cfg.toml:4:"), HasSubstr("low = -0.5"), HasSubstr("allowed 0 <= low <= 10")));
  // Open bound excludes the end point, closed includes it.
  EXPECT_THAT(error_of([&] { m.real("zero", RealRange::positive()); }), HasSubstr("allowed 0 < zero"));
  EXPECT_EQ(m.real("zero", RealRange::non_negative()), 0.0);
  EXPECT_THAT(error_of([&] { m.real("ten", RealRange::open(0, 10)); }), HasSubstr("allowed 0 < ten < 10"));
  EXPECT_EQ(m.real("ten", RealRange::closed(0, 10)), 10.0);
  EXPECT_THAT(error_of([&] { m.real("ten", RealRange::below(10)); }), HasSubstr("allowed ten < 10"));
  EXPECT_THAT(error_of([&] { m.integer("ten", IntRange::closed(1, 5)); }),
              HasSubstr("material.ten = 10 is out of range; allowed 1 <= ten <= 5"));
}

TEST(InputReader, BadChoiceListsAllowedAndSuggests) {
  auto d = doc("[contact]\nmodel = \"hertzz\"\nother = \"zzzzzzzz\"\n");
  auto c = d.root().table("contact");
  EXPECT_EQ(error_of([&] { c.choice("model", {"hooke", "hertz", "jkr"}); }),
            "cfg.toml:2:9: contact.model = \"hertzz\" is not one of \"hooke\", \"hertz\", \"jkr\"; "
            "did you mean \"hertz\"?");
  EXPECT_THAT(error_of([&] { c.choice("other", {"hooke", "hertz"}); }), Not(HasSubstr("did you mean")));
}

TEST(InputReader, NanAndInfAreErrors) {
  auto d = doc("a = nan\nb = inf\nc = -inf\nn = nan\nv = [1.0, nan, 2.0]\n");
  auto r = d.root();
  EXPECT_EQ(error_of([&] { r.real("a", RealRange::any()); }), "cfg.toml:1:5: a = nan is not a finite number");
  EXPECT_THAT(error_of([&] { r.real("b", RealRange::any()); }), HasSubstr("b = inf is not a finite number"));
  EXPECT_THAT(error_of([&] { r.real("c", RealRange::any(), 1.0); }), HasSubstr("c = -inf is not a finite"));
  EXPECT_THAT(error_of([&] { r.real_or_auto("n", RealRange::any()); }), HasSubstr("not a finite"));
  EXPECT_THAT(error_of([&] { r.integer("n", IntRange::any()); }), HasSubstr("not a finite"));
  EXPECT_THAT(error_of([&] { r.vec3("v", RealRange::any(), {0, 0, 0}); }),
              AllOf(StartsWith("cfg.toml:5:11"), HasSubstr("v (y) = nan")));
}

TEST(InputReader, IntegralFloatAcceptedForInteger) {
  auto d = doc("[sample]\nparticles = 2e4\nsteps = 2.5\nbig = 1e300\n");
  auto s = d.root().table("sample");
  EXPECT_EQ(s.integer("particles", IntRange::positive()), 20000);
  EXPECT_THAT(error_of([&] { s.integer("steps", IntRange::positive()); }),
              AllOf(StartsWith("cfg.toml:3:9"), HasSubstr("sample.steps: expected integer, got float 2.5")));
  EXPECT_THAT(error_of([&] { s.integer("big", IntRange::any()); }), HasSubstr("expected integer, got float 1e+300"));
}

TEST(InputReader, IntegerAcceptedForReal) {
  auto d = doc("x = 3\n");
  EXPECT_EQ(d.root().real("x", RealRange::positive()), 3.0);
}

TEST(InputReader, DefaultsWhenAbsentAndAbsentKeysAreStillKnown) {
  auto d = doc("[run]\n");
  auto r = d.root().table("run");
  EXPECT_EQ(r.real("dt", RealRange::positive(), 1e-6, "s"), 1e-6);
  EXPECT_EQ(r.integer("steps", IntRange::positive(), 100), 100);
  EXPECT_EQ(r.choice("model", {"hooke", "hertz"}, "hertz"), "hertz");
  EXPECT_EQ(r.string("name", "run"), "run");
  EXPECT_TRUE(r.boolean("restart", true));
  EXPECT_EQ(r.vec3("gravity", RealRange::any(), {0, 0, -9.81}), (std::array<double, 3>{0, 0, -9.81}));
  EXPECT_EQ(r.array_size("stage"), 0u);
  EXPECT_FALSE(r.optional_table("wall").has_value());
  EXPECT_FALSE(r.has("dt"));
  EXPECT_NO_THROW(r.finish());
  // Keys asked but absent still count as valid, so their typos get suggestions.
  auto d2 = doc("[run]\nstesp = 5\n");
  auto r2 = d2.root().table("run");
  r2.integer("steps", IntRange::positive(), 100);
  EXPECT_THAT(error_of([&] { r2.finish(); }), HasSubstr("did you mean 'steps'?"));
}

TEST(InputReader, RealOrAuto) {
  auto d = doc("a = \"auto\"\nb = 0.25\nc = \"manual\"\nd = -1\n");
  auto r = d.root();
  EXPECT_FALSE(r.real_or_auto("a", RealRange::positive()).has_value());
  EXPECT_EQ(r.real_or_auto("b", RealRange::positive()), 0.25);
  EXPECT_FALSE(r.real_or_auto("absent", RealRange::positive()).has_value());
  EXPECT_THAT(error_of([&] { r.real_or_auto("c", RealRange::positive()); }),
              HasSubstr("expected real or \"auto\", got string \"manual\""));
  EXPECT_THAT(error_of([&] { r.real_or_auto("d", RealRange::positive(), "m"); }),
              HasSubstr("allowed 0 < d (in m)"));
}

TEST(InputReader, SetOverrideScalarAndNested) {
  auto d = doc(kMaterial);
  d.apply_override("material.friction=0.3");
  d.apply_override("sample.particles = 500");
  d.apply_override("sample.psd.kind=lognormal");  // creates [sample.psd]; bare string
  d.apply_override("title=\"quoted\"");
  d.apply_override("material.radii=[1, 2.5]");
  auto r = d.root();
  auto m = r.table("material");
  EXPECT_EQ(m.real("friction", RealRange::closed(0, 10)), 0.3);
  EXPECT_EQ(m.real_list("radii", RealRange::positive()), (std::vector<double>{1, 2.5}));
  EXPECT_EQ(m.where("friction"), "--set material.friction=0.3");
  EXPECT_EQ(m.where("density"), "cfg.toml:4:1");
  auto s = r.table("sample");
  EXPECT_EQ(s.integer("particles", IntRange::positive()), 500);
  EXPECT_EQ(s.table("psd").choice("kind", {"lognormal", "uniform"}), "lognormal");
  EXPECT_EQ(r.string("title"), "quoted");
}

TEST(InputReader, SetOverrideArrayOfTablesIndex) {
  auto d = doc("[[stage]]\nsteps = 10\n[[stage]]\nsteps = 20\n");
  d.apply_override("stage.2.steps=100");
  d.apply_override("stage.1.dt=1e-5");
  auto r = d.root();
  ASSERT_EQ(r.array_size("stage"), 2u);
  auto s1 = r.array_table("stage", 0), s2 = r.array_table("stage", 1);
  EXPECT_EQ(s2.path(), "stage[2]");
  EXPECT_EQ(s1.integer("steps", IntRange::positive()), 10);
  EXPECT_EQ(s2.integer("steps", IntRange::positive()), 100);
  EXPECT_EQ(s1.real("dt", RealRange::positive()), 1e-5);
  EXPECT_THAT(error_of([&] { d.apply_override("stage.3.steps=1"); }),
              AllOf(StartsWith("--set stage.3.steps=1: index 3 is out of range"), HasSubstr("2 [[stage]]")));
  EXPECT_THAT(error_of([&] { d.apply_override("stage.0.steps=1"); }), HasSubstr("index 0 is out of range"));
  EXPECT_THAT(error_of([&] { d.apply_override("sample.2.steps=1"); }), HasSubstr("not an array of tables"));
  EXPECT_THAT(error_of([&] { d.apply_override("stage.2=1"); }), HasSubstr("expected a key after the index"));
  EXPECT_THAT(error_of([&] { d.apply_override("stage.2.steps"); }), HasSubstr("expected key=value"));
  EXPECT_THAT(error_of([&] { d.apply_override("stage..steps=1"); }), HasSubstr("malformed key"));
}

TEST(InputReader, BadSetValueReportsSetOrigin) {
  auto d = doc(std::string(kMaterial) + "[[stage]]\nsteps = 10\n");
  d.apply_override("material.friction=abc");
  d.apply_override("material.shear_modulus=-1");
  d.apply_override("stage.1.stesp=5");
  auto m = d.root().table("material");
  EXPECT_EQ(error_of([&] { m.real("friction", RealRange::closed(0, 10)); }),
            "--set material.friction=abc: material.friction: expected real, got string \"abc\"");
  EXPECT_THAT(error_of([&] { m.real("shear_modulus", RealRange::positive()); }),
              StartsWith("--set material.shear_modulus=-1: material.shear_modulus = -1 is out of range"));
  auto st = d.root().array_table("stage", 0);
  st.integer("steps", IntRange::positive());
  EXPECT_EQ(error_of([&] { st.finish(); }),
            "--set stage.1.stesp=5: unknown key 'stesp' in [stage[1]]; did you mean 'steps'?");
}

TEST(InputReader, SetIntoScalarIsAnError) {
  auto d = doc(kMaterial);
  EXPECT_THAT(error_of([&] { d.apply_override("material.density.x=1"); }),
              AllOf(StartsWith("--set material.density.x=1"), HasSubstr("'density' is not a table (it holds integer 2500)")));
}

TEST(InputReader, ArraysOfTablesAndVectors) {
  auto d = doc(
      "[[stage]]\nsteps = 1\n[[stage]]\nstepz = 2\n"
      "[box]\nlo = [0, 0, 0]\nhi = [1, 2]\nlist = []\nradii = [0.5, -1]\n"
      "[bad]\nstage = 3\n");
  auto r = d.root();
  EXPECT_THAT(error_of([&] { r.array_table("stage", 1).integer("steps", IntRange::positive()); }),
              AllOf(StartsWith("cfg.toml:3:"), HasSubstr("missing required key 'steps' in [stage[2]]")));
  EXPECT_THAT(error_of([&] { r.array_table("stage", 2); }), HasSubstr("only 2 [[stage]] tables"));
  auto b = r.table("box");
  EXPECT_EQ(b.vec3("lo", RealRange::any(), {9, 9, 9}), (std::array<double, 3>{0, 0, 0}));
  EXPECT_THAT(error_of([&] { b.vec3("hi", RealRange::any(), {9, 9, 9}); }),
              HasSubstr("box.hi: expected array of 3 reals, got array [ 1, 2 ]"));
  EXPECT_THAT(error_of([&] { b.real_list("list", RealRange::any()); }),
              HasSubstr("expected non-empty array of reals"));
  EXPECT_THAT(error_of([&] { b.real_list("radii", RealRange::positive()); }),
              AllOf(StartsWith("cfg.toml:9:15"), HasSubstr("box.radii[2] = -1 is out of range; allowed 0 < radii")));
  EXPECT_THAT(error_of([&] { r.table("bad").array_size("stage"); }),
              HasSubstr("bad.stage: expected array of tables ([[stage]]), got integer 3"));
}

TEST(InputReader, SameSubTableSharesAskedKeys) {
  auto d = doc(kMaterial);
  auto r = d.root();
  r.table("material").real("friction", RealRange::any());
  auto m = r.table("material");
  m.real("shear_modulus", RealRange::any());
  m.real("density", RealRange::any());
  EXPECT_NO_THROW(m.finish());
}

TEST(InputReader, GoodFullDocument) {
  auto d = doc(
      "title = \"column collapse\"\n"
      "[material]\nshear_modulus = 2.9e10\nfriction = 0.4\ndensity = 2650\n"
      "[contact]\nmodel = \"hertz\"\n"
      "[sample]\nparticles = 1e3\nradii = [0.1, 0.2, 0.4]\nseeds = [1, 2]\nperiodic = true\n"
      "dt = \"auto\"\ngravity = [0, 0, -9.81]\n"
      "[[stage]]\nsteps = 1000\n[[stage]]\nsteps = 5000\nshear_rate = 0.01\n");
  auto r = d.root();
  EXPECT_EQ(d.filename(), "cfg.toml");
  EXPECT_EQ(r.string("title"), "column collapse");
  auto m = r.table("material");
  EXPECT_EQ(m.real("shear_modulus", RealRange::positive(), "Pa"), 2.9e10);
  EXPECT_EQ(m.real("friction", RealRange::closed(0, 10)), 0.4);
  EXPECT_EQ(m.real("density", RealRange::positive()), 2650.0);
  EXPECT_EQ(m.real("restitution", RealRange::open_closed(0, 1), 0.9), 0.9);
  m.finish();
  auto c = r.table("contact");
  EXPECT_EQ(c.choice("model", {"hooke", "hertz"}), "hertz");
  c.finish();
  auto s = r.table("sample");
  EXPECT_EQ(s.path(), "sample");
  EXPECT_EQ(s.integer("particles", IntRange::positive()), 1000);
  EXPECT_EQ(s.real_list("radii", RealRange::positive()), (std::vector<double>{0.1, 0.2, 0.4}));
  EXPECT_EQ(s.integer_list("seeds", IntRange::non_negative()), (std::vector<int64_t>{1, 2}));
  EXPECT_TRUE(s.boolean("periodic", false));
  EXPECT_FALSE(s.real_or_auto("dt", RealRange::positive(), "s").has_value());
  EXPECT_EQ(s.vec3("gravity", RealRange::any(), {0, 0, 0}, "m/s^2"), (std::array<double, 3>{0, 0, -9.81}));
  EXPECT_EQ(s.where("particles"), "cfg.toml:9:1");
  s.finish();
  ASSERT_EQ(r.array_size("stage"), 2u);
  const int64_t expect_steps[] = {1000, 5000};
  for (size_t i = 0; i < 2; ++i) {
    auto st = r.array_table("stage", i);
    EXPECT_EQ(st.integer("steps", IntRange::positive()), expect_steps[i]);
    EXPECT_EQ(st.real("shear_rate", RealRange::non_negative(), 0.0), i == 0 ? 0.0 : 0.01);
    st.finish();
  }
  EXPECT_NO_THROW(r.finish());
}
