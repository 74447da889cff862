#pragma once
// A dense random periodic packing for tests: a non-touching random cloud (app/sample.hpp),
// compressed affinely to the requested solid fraction (overlaps appear; fine for data-movement
// and determinism tests, and for short dynamic runs with a suitably small time step).
#include <cmath>

#include "app/sample.hpp"

namespace polydem::testing {

inline app::GeneratedSample dense_packing(const std::string& psd, double size_ratio, std::int64_t count,
                                          double solid_fraction, std::uint64_t seed, double d_max = 1e-3) {
  app::SampleConfig s;
  s.psd = psd;
  s.size_ratio = size_ratio;
  s.d_max = d_max;
  s.particles = count;
  s.seed = seed;
  s.solid_fraction = 0.15;
  app::GeneratedSample g = app::generate_random_cloud(s, 2650.0);
  const double scale = std::cbrt(s.solid_fraction / solid_fraction);
  for (auto& x : g.particles.position)
    for (int d = 0; d < 3; ++d) x[d] *= scale;
  for (int d = 0; d < 3; ++d) g.box.length[d] *= scale;
  return g;
}

}  // namespace polydem::testing
