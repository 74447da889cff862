// The driver's start checks (app/run_checks.hpp): the worst initial overlap found by the
// per-level cell grids is the brute-force one, on a compressed polydisperse cloud with overlaps
// through periodic images; the density of a sample's masses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "app/run_checks.hpp"
#include "protocol/sample.hpp"

using namespace polydem;
using namespace polydem::app;

namespace {
WorstOverlap brute_force(const PeriodicBox& box, const HostParticles& p) {
  WorstOverlap w;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const Vec3 dx = box.minimum_image(p.position[i] - p.position[j]);
      const double d = std::sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]);
      const double overlap = p.radius[i] + p.radius[j] - d;
      if (overlap <= 0.0) continue;
      const double ratio = overlap / std::min(p.radius[i], p.radius[j]);
      if (ratio > w.ratio) w = WorstOverlap{ratio, std::min(p.id[i], p.id[j]), std::max(p.id[i], p.id[j]), overlap};
    }
  return w;
}
}  // namespace

TEST(RunChecks, WorstOverlapIsTheBruteForceOneAtAnySizeRatio) {
  for (double ratio : {1.0, 5.0, 30.0}) {
    SampleConfig s;
    s.psd = ratio == 1.0 ? "mono" : "log-linear";
    s.size_ratio = ratio;
    s.d_max = 1e-3;
    s.particles = 1500;
    s.solid_fraction = 0.1;
    GeneratedSample g = generate_random_cloud(s, 2650.0);
    EXPECT_EQ(worst_overlap(g.box, g.particles).ratio, 0.0) << "a generated cloud does not touch";
    compress_affinely(g, 0.1, 0.7);
    const WorstOverlap fast = worst_overlap(g.box, g.particles), slow = brute_force(g.box, g.particles);
    ASSERT_GT(slow.ratio, 0.0);
    EXPECT_EQ(fast.ratio, slow.ratio) << "size ratio " << ratio;
    EXPECT_EQ(fast.id_i, slow.id_i);
    EXPECT_EQ(fast.id_j, slow.id_j);
  }
}

TEST(RunChecks, MassDensityOfASample) {
  HostParticles p;
  p.add_sphere(1, Vec3{{0.0, 0.0, 0.0}}, 1e-3, 2650.0);
  p.add_sphere(2, Vec3{{1.0, 0.0, 0.0}}, 2e-3, 2650.0);
  EXPECT_NEAR(mass_density(p), 2650.0, 1e-9);
  EXPECT_LT(largest_density_difference(p, 2650.0), 1e-12);
  EXPECT_NEAR(largest_density_difference(p, 1325.0), 1.0, 1e-12);
}
