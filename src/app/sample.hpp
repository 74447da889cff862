#pragma once
//! Sample generation: diameters drawn from a particle size distribution and placed as a random,
//! non-touching cloud in a cubic periodic box, reproducible from a seed.
#include <cstdint>
#include <string>
#include <vector>

#include "app/config.hpp"
#include "core/box.hpp"
#include "core/particles.hpp"

namespace polydem::app {

//! Diameters for `count` particles, d in [d_max/size_ratio, d_max], by stratified inverse-CDF
//! sampling of the number distribution (so the realised PSD follows the requested one closely):
//!  - "log-linear": equal solid volume per log-diameter bin, number density ∝ d^-4;
//!  - "linear": equal solid volume per linear-diameter bin, number density ∝ d^-3;
//!  - "mono": all d_max.
//! Returned in random order (seeded).
std::vector<double> sample_diameters(const std::string& psd, double size_ratio, double d_max,
                                     std::int64_t count, std::uint64_t seed);

struct GeneratedSample {
  PeriodicBox box;
  HostParticles particles;
};

//! A random cloud of non-overlapping spheres at the requested solid fraction, in a cube.
//! Largest first, random sequential addition with a cell grid; throws if it cannot place one.
GeneratedSample generate_random_cloud(const SampleConfig& sample, double density);

}  // namespace polydem::app
