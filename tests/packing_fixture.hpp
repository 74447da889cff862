#pragma once
// A dense random periodic packing for tests: a non-touching random cloud (protocol/sample.hpp),
// compressed affinely to the requested solid fraction (overlaps appear; fine for data-movement
// and determinism tests, and for short dynamic runs with a suitably small time step).
#include <cmath>
#include <random>

#include "protocol/sample.hpp"
#include "run/simulation.hpp"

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
  app::compress_affinely(g, s.solid_fraction, solid_fraction);
  return g;
}

//! A frictional granular gas under box shear: a non-touching cloud (solid fraction 0.3, 1000
//! spheres, log-linear PSD at ratio 5) with fast random velocities and spins, so that contacts
//! form, slide and break and the lists are rebuilt and re-sorted throughout a short run.
inline app::SimulationState gas_state() {
  app::SampleConfig sample;
  sample.psd = "log-linear";
  sample.size_ratio = 5.0;
  sample.d_max = 1e-3;
  sample.particles = 1000;
  sample.seed = 8;
  sample.solid_fraction = 0.3;
  app::GeneratedSample g = app::generate_random_cloud(sample, 2650.0);
  std::mt19937_64 rng(2);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (std::size_t i = 0; i < g.particles.size(); ++i) {
    g.particles.velocity[i] = Vec3{{5.0 * n01(rng), 5.0 * n01(rng), 5.0 * n01(rng)}};
    g.particles.angular_velocity[i] = Vec3{{2e3 * n01(rng), 2e3 * n01(rng), 2e3 * n01(rng)}};
  }
  app::SimulationState s;
  s.box = g.box;
  s.box.strain_rate = Vec3{{-20.0, 10.0, 10.0}};  // shear: the affine term of the contacts too
  s.timestep = 5e-9;
  s.particles.copy_from_host(g.particles);
  return s;
}

}  // namespace polydem::testing
