// Sample generation: diameters follow the requested PSD (analytic volume CDF), the cloud is
// non-touching through periodic images, and the same seed gives the same sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "protocol/sample.hpp"

using namespace polydem;
using namespace polydem::app;

namespace {
//! Fraction of solid volume in particles of diameter <= d, analytic for each PSD family.
double volume_cdf(const std::string& psd, double d, double d_min, double d_max) {
  if (psd == "log-linear") return std::log(d / d_min) / std::log(d_max / d_min);
  return (d - d_min) / (d_max - d_min);  // "linear": uniform volume density in d
}
}  // namespace

class PsdFamilies : public ::testing::TestWithParam<std::string> {};

TEST_P(PsdFamilies, RealisedVolumeCdfMatchesRequested) {
  const std::string psd = GetParam();
  const double chi = 10.0, d_max = 1.0;
  const auto d = sample_diameters(psd, chi, d_max, 20000, 3);
  double total = 0.0;
  for (double x : d) total += x * x * x;
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_GE(sorted.front(), d_max / chi * (1 - 1e-12));
  EXPECT_LE(sorted.back(), d_max * (1 + 1e-12));
  // Kolmogorov-type distance between realised and analytic volume CDFs.
  double acc = 0.0, worst = 0.0;
  for (double x : sorted) {
    acc += x * x * x / total;
    worst = std::max(worst, std::fabs(acc - volume_cdf(psd, x, d_max / chi, d_max)));
  }
  EXPECT_LT(worst, 5e-3) << psd;
}
INSTANTIATE_TEST_SUITE_P(Sample, PsdFamilies, ::testing::Values("log-linear", "linear"));

TEST(Sample, CloudIsNonTouchingAndReproducible) {
  SampleConfig s;
  s.psd = "log-linear";
  s.size_ratio = 5.0;
  s.d_max = 1e-3;
  s.particles = 1500;
  s.seed = 42;
  s.solid_fraction = 0.15;
  const GeneratedSample a = generate_random_cloud(s, 2650.0);
  const GeneratedSample b = generate_random_cloud(s, 2650.0);
  ASSERT_EQ(a.particles.size(), 1500u);
  double solid = 0.0;
  for (std::size_t i = 0; i < a.particles.size(); ++i) {
    const double r = a.particles.radius[i];
    solid += 4.0 / 3.0 * M_PI * r * r * r;
    EXPECT_EQ(a.particles.position[i][0], b.particles.position[i][0]);
    EXPECT_EQ(a.particles.radius[i], b.particles.radius[i]);
    for (std::size_t j = i + 1; j < a.particles.size(); ++j) {  // brute force over all pairs
      const Vec3 dx = a.box.minimum_image(a.particles.position[i] - a.particles.position[j]);
      const double contact = r + a.particles.radius[j];
      ASSERT_GE(norm2(dx), contact * contact) << i << " " << j;
    }
  }
  EXPECT_NEAR(solid / a.box.volume(), 0.15, 1e-9);
  s.seed = 43;
  const GeneratedSample c = generate_random_cloud(s, 2650.0);
  EXPECT_NE(a.particles.position[0][0], c.particles.position[0][0]);
}

TEST(Sample, GradingCurveIsReproducedByVolume) {
  // A gap-graded curve (fractions of solid volume passing each diameter).
  const GradingCurve curve{{0.1e-3, 0.2e-3, 0.5e-3, 1.0e-3}, {0.0, 0.3, 0.5, 1.0}};
  const auto d = sample_diameters(curve, 30000, 9);
  double total = 0.0;
  for (double x : d) total += x * x * x;
  for (std::size_t k = 0; k < curve.diameter.size(); ++k) {
    double passing = 0.0;
    for (double x : d)
      if (x <= curve.diameter[k] * (1 + 1e-12)) passing += x * x * x;
    EXPECT_NEAR(passing / total, curve.passing[k], 5e-3) << "at d = " << curve.diameter[k];
  }
  // Between the points the volume CDF is linear in log d: check at a midpoint.
  const double mid = std::sqrt(0.2e-3 * 0.5e-3);
  double below = 0.0;
  for (double x : d)
    if (x <= mid) below += x * x * x;
  EXPECT_NEAR(below / total, 0.4, 5e-3);
}

TEST(Sample, GradingCurveFileAndErrors) {
  const std::string path = "grading_test.csv";
  {
    std::ofstream f(path);
    f << "# diameter (m), passing\n1e-4, 0\n1e-3, 1\n";
  }
  const GradingCurve c = read_grading_curve(path);
  ASSERT_EQ(c.diameter.size(), 2u);
  // Two points, log-linear between: the same distribution as the "log-linear" family.
  const auto a = sample_diameters(c, 5000, 1);
  const auto b = sample_diameters("log-linear", 10.0, 1e-3, 5000, 1);
  std::vector<double> sa = a, sb = b;
  std::sort(sa.begin(), sa.end());
  std::sort(sb.begin(), sb.end());
  for (std::size_t i = 0; i < sa.size(); i += 500) EXPECT_NEAR(sa[i] / sb[i], 1.0, 2e-3) << i;
  {
    std::ofstream f(path);
    f << "1e-4 0\n5e-5 1\n";
  }
  try {
    read_grading_curve(path);
    FAIL() << "decreasing diameters accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  std::remove(path.c_str());
}

// Issue 19, item 8: stratified sampling puts the largest of N diameters where the number fraction
// above it is 0.5 / N, so a wide log-linear PSD misses its coarse end at a few thousand
// particles. size_ratio_reach() says so, and the count it names does reach the coarse end.
TEST(SampleSizeRatio, WideDistributionNamesTheCountThatReachesItsLargestSizes) {
  SampleConfig s;
  s.psd = "log-linear";
  s.size_ratio = 100.0;
  s.d_max = 1.0;
  const auto few = sample_diameters(s.psd, s.size_ratio, s.d_max, 3000, 1);
  const SizeRatioReach short_of = size_ratio_reach(s, few);
  EXPECT_FALSE(short_of.reached);
  EXPECT_LT(short_of.realised, 0.5 * s.size_ratio);
  EXPECT_GT(short_of.particles_needed, 3000);
  const auto enough = sample_diameters(s.psd, s.size_ratio, s.d_max, short_of.particles_needed, 1);
  const SizeRatioReach reached = size_ratio_reach(s, enough);
  EXPECT_TRUE(reached.reached);
  EXPECT_GE(*std::max_element(enough.begin(), enough.end()), kLargestSizes * s.d_max);
  // A tenth of that count does not.
  const auto tenth = sample_diameters(s.psd, s.size_ratio, s.d_max, short_of.particles_needed / 10, 1);
  EXPECT_FALSE(size_ratio_reach(s, tenth).reached);
  // A narrow PSD at the same count reaches it.
  s.size_ratio = 5.0;
  EXPECT_TRUE(size_ratio_reach(s, sample_diameters(s.psd, s.size_ratio, s.d_max, 3000, 1)).reached);
}

// The same for a grading curve: the estimate follows the curve's number distribution.
TEST(SampleSizeRatio, GradingCurveEstimateReachesItsLargestSizes) {
  SampleConfig s;
  s.psd = "curve";
  s.grading_diameter = {0.01, 0.1, 1.0};
  s.grading_passing = {0.0, 0.5, 1.0};
  const GradingCurve curve{s.grading_diameter, s.grading_passing};
  const SizeRatioReach short_of = size_ratio_reach(s, sample_diameters(curve, 2000, 1));
  ASSERT_FALSE(short_of.reached);
  EXPECT_TRUE(size_ratio_reach(s, sample_diameters(curve, short_of.particles_needed, 1)).reached);
}
