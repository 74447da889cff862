#pragma once
//! Sample generation: diameters drawn from a particle size distribution and placed as a random,
//! non-touching cloud in a cubic periodic box, reproducible from a seed.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/box.hpp"
#include "core/particles.hpp"
#include "protocol/sample_config.hpp"

namespace polydem::app {

//! Diameters for `count` particles, d in [d_max/size_ratio, d_max], by stratified inverse-CDF
//! sampling of the number distribution (so the realised PSD follows the requested one closely):
//!  - "log-linear": equal solid volume per log-diameter bin, number density ∝ d^-4;
//!  - "linear": equal solid volume per linear-diameter bin, number density ∝ d^-3;
//!  - "mono": all d_max.
//! Returned in random order (seeded).
std::vector<double> sample_diameters(const std::string& psd, double size_ratio, double d_max,
                                     std::int64_t count, std::uint64_t seed);

//! A grading curve: diameters (m, ascending) and the fraction of solid volume in particles no
//! larger than each (the "percent passing" of a sieve analysis, as a fraction, ascending to 1).
struct GradingCurve {
  std::vector<double> diameter, passing;
};

//! Diameters for `count` particles following a grading curve: the volume CDF is interpolated
//! linearly in log d between the points, turned into a number density (volume density / d³) on a
//! fine log grid, and sampled by stratified inverse CDF, then shuffled (seeded).
std::vector<double> sample_diameters(const GradingCurve& curve, std::int64_t count, std::uint64_t seed);

//! Reads a grading curve from a CSV/whitespace file of "diameter passing" rows ('#' comments).
//! Throws std::runtime_error naming the file and line.
GradingCurve read_grading_curve(const std::string& path);

//! Throws std::invalid_argument unless diameters are positive and increasing and `passing`
//! increases from >= 0 to exactly 1.
void check_grading_curve(const GradingCurve& curve);

//! The number fraction of the [sample] psd's particles larger than d (the distribution, not a draw).
double number_fraction_above(const SampleConfig& sample, double d);

//! "The largest sizes present": a particle of at least this fraction of d_max.
constexpr double kLargestSizes = 0.9;

//! The size ratio a draw realised against the requested one. Stratified sampling puts the
//! largest of N particles where the number fraction above it is 0.5 / N, so a wide distribution
//! needs many particles before its coarse end appears (size_ratio = 100, log-linear: about
//! 1.35e6 for a particle above 0.9 d_max).
struct SizeRatioReach {
  double requested = 1.0, realised = 1.0;
  bool reached = true;                //!< the largest diameter is at least kLargestSizes d_max
  std::int64_t particles_needed = 0;  //!< the count whose draw has one above kLargestSizes d_max
};
SizeRatioReach size_ratio_reach(const SampleConfig& sample, const std::vector<double>& diameters);

struct GeneratedSample {
  PeriodicBox box;
  HostParticles particles;
};

//! Told how many of the spheres are placed (from time to time, and once at the end); may be empty.
using PlacementProgress = std::function<void(std::size_t placed, std::size_t total)>;

//! A random cloud of non-overlapping spheres at the requested solid fraction, in a cube.
//! Largest first, random sequential addition with a cell grid; throws if it cannot place one.
//! `progress`: see PlacementProgress (the cloud does not depend on it).
GeneratedSample generate_random_cloud(const SampleConfig& sample, double density,
                                      const PlacementProgress& progress = {});

//! Flags of the particles read from a data file by their LAMMPS type (`type[i]` of particle i):
//! [sample] frozen_types (particle_flag::frozen), fixed_rotation_types (fixed_rotation).
void flag_particles_by_type(HostParticles& particles, const std::vector<int>& type, const SampleConfig& sample);

//! Shrinks the box and every position affinely about box.lo, from solid fraction `from` to `to`
//! (overlaps allowed): a dense packing for benchmarks and tests without a compression run.
void compress_affinely(GeneratedSample& sample, double from, double to);

}  // namespace polydem::app
