// Progress and exit statuses: the ETA of a stage from the measure it really ends on (axial strain
// for a triaxial stage, "unknown" for a servo's equilibrium, the step count for a run), the
// progress reporter's plain lines in a log, the sample's placement progress, and the mapping of
// the exceptions that end a run to the documented exit statuses.
#include <gtest/gtest.h>

#include <cstdio>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "analysis/progress.hpp"
#include "analysis/thermo.hpp"
#include "app/exit_status.hpp"
#include "app/input_reader.hpp"
#include "protocol/sample.hpp"
#include "run/contact_module.hpp"

using namespace polydem;
using namespace polydem::app;

namespace {
std::string read_all(std::FILE* f) {
  std::rewind(f);
  std::string text;
  char buffer[4096];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) text.append(buffer, n);
  return text;
}
}  // namespace

TEST(Progress, EtaOfALinearMeasure) {
  // A measure going linearly at 0.025 per second: at 10 s it is at 0.25, 30 s to go.
  for (double t : {2.0, 10.0, 30.0}) {
    const double now = 0.025 * t;
    ASSERT_TRUE(eta_seconds(t, 0.0, now).has_value());
    EXPECT_NEAR(*eta_seconds(t, 0.0, now), 40.0 - t, 1e-9);
  }
  // From a restart at 0.5: the rate counts from there.
  EXPECT_NEAR(*eta_seconds(10.0, 0.5, 0.75), 10.0, 1e-9);
  EXPECT_FALSE(eta_seconds(10.0, 0.3, 0.3).has_value());  // not moved: no estimate
  EXPECT_FALSE(eta_seconds(0.0, 0.0, 0.0).has_value());
  EXPECT_EQ(*eta_seconds(5.0, 0.2, 1.0), 0.0);
}

TEST(Progress, TriaxialStageEtaComesFromTheStrainNotMaxSteps) {
  // 1 % of max_steps and half of the target strain after 10 s: 10 s to go, not 990 s.
  StageEnd triaxial;
  triaxial.kind = StageEnd::Kind::measure;
  StageProgress p;
  p.elapsed = 10.0;
  p.steps_now = 0.01;
  p.measure_now = 0.5;
  ASSERT_TRUE(stage_eta(triaxial, p).has_value());
  EXPECT_NEAR(*stage_eta(triaxial, p), 10.0, 1e-9);
  // max_steps first: the earlier end wins.
  p.steps_now = 0.8;
  EXPECT_NEAR(*stage_eta(triaxial, p), 2.5, 1e-9);
  // A wall-time budget of 12 s ends it after 2 more seconds.
  p.steps_now = 0.01;
  triaxial.wall_seconds = 12.0;
  EXPECT_NEAR(*stage_eta(triaxial, p), 2.0, 1e-9);
  // A run stage counts to its steps.
  StageEnd run;
  p.steps_now = 0.25;
  EXPECT_NEAR(*stage_eta(run, p), 30.0, 1e-9);
}

TEST(Progress, ServoStageEtaIsUnknown) {
  StageEnd servo;
  servo.kind = StageEnd::Kind::unforeseeable;
  StageProgress p;
  p.elapsed = 10.0;
  p.steps_now = 0.5;
  EXPECT_FALSE(stage_eta(servo, p).has_value());
}

TEST(Progress, ReporterWritesPlainLinesToALog) {
  std::FILE* log = std::tmpfile();
  ASSERT_NE(log, nullptr);
  ProgressReporter r("placed", 1000, false, 0.0, log);
  for (std::size_t k = 0; k <= 1000; k += 7) r.update(k);
  r.update(1000);
  r.finish();
  const std::string text = read_all(log);
  std::fclose(log);
  EXPECT_EQ(text.find('\033'), std::string::npos) << text;
  EXPECT_EQ(text.find('\r'), std::string::npos) << text;
  std::size_t lines = 0;
  for (char c : text) lines += c == '\n';
  EXPECT_EQ(lines, 10u) << text;  // 10 % ... 90 %, then the end
  EXPECT_NE(text.find("(50 %)"), std::string::npos) << text;
  EXPECT_NE(text.find("placed: 1000 in"), std::string::npos) << text;
}

TEST(Progress, ReporterStaysQuietInALogForAShortLoop) {
  std::FILE* log = std::tmpfile();
  ASSERT_NE(log, nullptr);
  ProgressReporter r("placed", 1000, false, 60.0, log);
  for (std::size_t k = 0; k <= 1000; ++k) r.update(k);
  r.finish();
  EXPECT_EQ(read_all(log), "");
  std::fclose(log);
}

TEST(Progress, ReporterRewritesOneLineOnATerminal) {
  std::FILE* tty = std::tmpfile();
  ASSERT_NE(tty, nullptr);
  ProgressReporter r("placed", 100, true, 0.0, tty);
  r.update(10);  // within the first second: nothing yet
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  r.update(40);
  r.finish();
  const std::string text = read_all(tty);
  std::fclose(tty);
  EXPECT_NE(text.find("\r\033[K  placed: 40 of 100 (40 %)"), std::string::npos) << text;
  EXPECT_NE(text.find("\r\033[K  placed: 100 in"), std::string::npos) << text;
}

TEST(Progress, SamplePlacementReportsItsProgress) {
  SampleConfig s;
  s.psd = "log-linear";
  s.size_ratio = 3.0;
  s.d_max = 1e-3;
  s.particles = 9000;
  s.seed = 5;
  std::vector<std::size_t> seen;
  const GeneratedSample with = generate_random_cloud(s, 2650.0, [&](std::size_t placed, std::size_t total) {
    EXPECT_EQ(total, 9000u);
    seen.push_back(placed);
  });
  ASSERT_GE(seen.size(), 3u);
  EXPECT_EQ(seen.back(), 9000u);
  for (std::size_t k = 1; k < seen.size(); ++k) EXPECT_GT(seen[k], seen[k - 1]);
  // The same cloud as without a reporter.
  const GeneratedSample without = generate_random_cloud(s, 2650.0);
  ASSERT_EQ(with.particles.size(), without.particles.size());
  for (std::size_t i = 0; i < with.particles.size(); ++i)
    for (int d = 0; d < 3; ++d) ASSERT_EQ(with.particles.position[i][d], without.particles.position[i][d]);
}

TEST(ExitStatuses, ExceptionsMapToTheDocumentedStatuses) {
  EXPECT_EQ(code(ExitStatus::success), 0);
  EXPECT_EQ(exit_status_of(std::invalid_argument("deck")), ExitStatus::input);
  EXPECT_EQ(exit_status_of(InputError("deck")), ExitStatus::input);
  EXPECT_EQ(exit_status_of(DataError("file")), ExitStatus::data);
  EXPECT_EQ(exit_status_of(SafetyStop("overlap")), ExitStatus::safety_stop);
  EXPECT_EQ(exit_status_of(std::runtime_error("io")), ExitStatus::failure);
  EXPECT_EQ(exit_status_of(std::logic_error("bug")), ExitStatus::failure);
  // CLI11's codes (105 validation, 106 required, 109 extras, 114 argument mismatch) are input errors.
  for (int cli11 : {105, 106, 109, 114}) EXPECT_EQ(exit_status_of_cli(cli11), ExitStatus::input);
  EXPECT_EQ(exit_status_of_cli(0), ExitStatus::success);
  // Distinct values: job scripts tell them apart.
  const std::vector<int> all{code(ExitStatus::success), code(ExitStatus::failure), code(ExitStatus::input),
                             code(ExitStatus::data), code(ExitStatus::safety_stop),
                             code(ExitStatus::stopped_by_signal), code(ExitStatus::wall_time)};
  for (std::size_t a = 0; a < all.size(); ++a)
    for (std::size_t b = a + 1; b < all.size(); ++b) EXPECT_NE(all[a], all[b]);
}
