#include "protocol/sample.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <numeric>
#include <random>
#include <stdexcept>
#include <unordered_map>

namespace polydem::app {

namespace {
constexpr double pi = 3.14159265358979323846;
}

std::vector<double> sample_diameters(const std::string& psd, double size_ratio, double d_max,
                                     std::int64_t count, std::uint64_t seed) {
  std::vector<double> d(static_cast<std::size_t>(count), d_max);
  const double d_min = d_max / size_ratio;
  if (psd != "mono" && size_ratio > 1.0) {
    // Number density ∝ d^-(k+1): inverse CDF d(u) = (d_min^-k − u (d_min^-k − d_max^-k))^(-1/k).
    const double k = psd == "log-linear" ? 3.0 : psd == "linear" ? 2.0 : 0.0;
    if (k == 0.0) throw std::invalid_argument("unknown psd '" + psd + "'");
    const double a = std::pow(d_min, -k), b = std::pow(d_max, -k);
    for (std::int64_t i = 0; i < count; ++i) {
      const double u = (static_cast<double>(i) + 0.5) / static_cast<double>(count);
      d[static_cast<std::size_t>(i)] = std::pow(a - u * (a - b), -1.0 / k);
    }
  }
  std::mt19937_64 rng(seed);
  std::shuffle(d.begin(), d.end(), rng);
  return d;
}

void check_grading_curve(const GradingCurve& c) {
  if (c.diameter.size() < 2 || c.diameter.size() != c.passing.size())
    throw std::invalid_argument("a grading curve needs at least two (diameter, passing) points");
  for (std::size_t k = 0; k < c.diameter.size(); ++k) {
    if (!(c.diameter[k] > 0.0)) throw std::invalid_argument("grading curve: diameters must be positive");
    if (k > 0 && !(c.diameter[k] > c.diameter[k - 1]))
      throw std::invalid_argument("grading curve: diameters must increase");
    if (k > 0 && c.passing[k] < c.passing[k - 1])
      throw std::invalid_argument("grading curve: passing fractions must not decrease");
  }
  if (c.passing.front() < 0.0 || c.passing.back() != 1.0)
    throw std::invalid_argument("grading curve: passing fractions must run from >= 0 to exactly 1");
}

namespace {

//! The number CDF of a grading curve on a fine log grid: dN ∝ dV / d³, dV from the piecewise
//! log-linear volume CDF. The first point's passing fraction (material finer than the smallest
//! diameter) goes to it.
struct NumberCdf {
  std::vector<double> grid, number;
};
NumberCdf number_cdf(const GradingCurve& c) {
  const int cells = 20000;
  const double log_lo = std::log(c.diameter.front()), log_hi = std::log(c.diameter.back());
  std::vector<double> grid(cells + 1), number(cells + 1, 0.0);
  auto volume_cdf = [&c](double d) {
    std::size_t k = 1;
    while (k + 1 < c.diameter.size() && d > c.diameter[k]) ++k;
    const double t = std::log(d / c.diameter[k - 1]) / std::log(c.diameter[k] / c.diameter[k - 1]);
    return c.passing[k - 1] + std::clamp(t, 0.0, 1.0) * (c.passing[k] - c.passing[k - 1]);
  };
  for (int i = 0; i <= cells; ++i) grid[i] = std::exp(log_lo + (log_hi - log_lo) * i / cells);
  number[0] = c.passing.front() / std::pow(grid[0], 3);
  for (int i = 1; i <= cells; ++i) {
    const double d_mid = std::sqrt(grid[i - 1] * grid[i]);
    number[i] = number[i - 1] + (volume_cdf(grid[i]) - volume_cdf(grid[i - 1])) / std::pow(d_mid, 3);
  }
  return NumberCdf{std::move(grid), std::move(number)};
}

}  // namespace

std::vector<double> sample_diameters(const GradingCurve& c, std::int64_t count, std::uint64_t seed) {
  check_grading_curve(c);
  const NumberCdf cdf = number_cdf(c);
  const std::vector<double>& grid = cdf.grid;
  const std::vector<double>& number = cdf.number;
  const int cells = static_cast<int>(grid.size()) - 1;
  std::vector<double> d(static_cast<std::size_t>(count));
  for (std::int64_t n = 0; n < count; ++n) {
    const double target = (static_cast<double>(n) + 0.5) / static_cast<double>(count) * number[cells];
    const auto it = std::lower_bound(number.begin(), number.end(), target);
    const std::size_t i = static_cast<std::size_t>(it - number.begin());
    if (i == 0) {
      d[static_cast<std::size_t>(n)] = grid[0];
    } else {  // interpolate in log d within the cell
      const double f = (target - number[i - 1]) / (number[i] - number[i - 1]);
      d[static_cast<std::size_t>(n)] = grid[i - 1] * std::pow(grid[i] / grid[i - 1], f);
    }
  }
  std::mt19937_64 rng(seed);
  std::shuffle(d.begin(), d.end(), rng);
  return d;
}

GradingCurve read_grading_curve(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open grading curve file '" + path + "'");
  GradingCurve c;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    double d, passing;
    if (!(ls >> d)) continue;  // blank or comment
    if (!(ls >> passing))
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": expected 'diameter passing'");
    c.diameter.push_back(d);
    c.passing.push_back(passing);
  }
  try {
    check_grading_curve(c);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  return c;
}

double number_fraction_above(const SampleConfig& s, double d) {
  if (s.psd == "curve") {
    const NumberCdf cdf = number_cdf(GradingCurve{s.grading_diameter, s.grading_passing});
    if (d <= cdf.grid.front()) return 1.0;
    if (d >= cdf.grid.back()) return 0.0;
    const auto it = std::lower_bound(cdf.grid.begin(), cdf.grid.end(), d);
    const std::size_t i = static_cast<std::size_t>(it - cdf.grid.begin());
    const double f = std::log(d / cdf.grid[i - 1]) / std::log(cdf.grid[i] / cdf.grid[i - 1]);
    const double below = cdf.number[i - 1] + f * (cdf.number[i] - cdf.number[i - 1]);
    return 1.0 - below / cdf.number.back();
  }
  const double d_min = s.d_max / s.size_ratio;
  if (s.psd == "mono" || s.size_ratio <= 1.0) return d <= s.d_max ? 1.0 : 0.0;
  if (d <= d_min) return 1.0;
  if (d >= s.d_max) return 0.0;
  const double k = s.psd == "log-linear" ? 3.0 : 2.0;
  return (std::pow(d, -k) - std::pow(s.d_max, -k)) / (std::pow(d_min, -k) - std::pow(s.d_max, -k));
}

SizeRatioReach size_ratio_reach(const SampleConfig& s, const std::vector<double>& diameters) {
  SizeRatioReach r;
  const double d_max = s.psd == "curve" ? s.grading_diameter.back() : s.d_max;
  r.requested = s.psd == "curve" ? s.grading_diameter.back() / s.grading_diameter.front() : s.size_ratio;
  if (diameters.empty()) return r;
  const auto [lo, hi] = std::minmax_element(diameters.begin(), diameters.end());
  r.realised = *hi / *lo;
  r.reached = *hi >= kLargestSizes * d_max;
  // The stratified draw's largest diameter is where the number fraction above it is 0.5 / N.
  const double above = number_fraction_above(s, kLargestSizes * d_max);
  r.particles_needed = above > 0.0 ? static_cast<std::int64_t>(std::ceil(0.5 / above)) : 0;
  return r;
}

GeneratedSample generate_random_cloud(const SampleConfig& s, double density, const PlacementProgress& progress) {
  std::vector<double> diameter =
      s.psd == "curve" ? sample_diameters(GradingCurve{s.grading_diameter, s.grading_passing}, s.particles, s.seed)
                       : sample_diameters(s.psd, s.size_ratio, s.d_max, s.particles, s.seed);
  double solid_volume = 0.0;
  for (double d : diameter) solid_volume += pi / 6.0 * d * d * d;
  const double side = std::cbrt(solid_volume / s.solid_fraction);
  const double d_largest = *std::max_element(diameter.begin(), diameter.end());
  if (side < 2.0 * d_largest)
    throw std::runtime_error("sample: box side " + std::to_string(side) +
                             " m is under twice the largest diameter; use more particles");

  GeneratedSample out;
  out.box.lo = Vec3{{0.0, 0.0, 0.0}};
  out.box.length = Vec3{{side, side, side}};

  // Place the largest first: they are the hardest to fit. Ids follow the (shuffled) draw order.
  std::vector<std::size_t> order(diameter.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return diameter[a] > diameter[b]; });

  const int cells = std::max(1, static_cast<int>(side / d_largest));
  const double cell = side / cells;
  std::unordered_map<long long, std::vector<std::size_t>> grid;  // cell -> placed indices
  auto key = [cells](int i, int j, int k) {
    auto m = [cells](int a) { return ((a % cells) + cells) % cells; };
    return (static_cast<long long>(m(i)) * cells + m(j)) * cells + m(k);
  };
  std::vector<Vec3> placed_x(diameter.size());
  std::mt19937_64 rng(s.seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> uniform(0.0, side);
  const PeriodicBox& box = out.box;
  out.particles.id.reserve(diameter.size());

  for (std::size_t n = 0; n < order.size(); ++n) {
    if (progress && n % 4096 == 0) progress(n, order.size());
    const std::size_t p = order[n];
    const double r = 0.5 * diameter[p];
    bool ok = false;
    for (int attempt = 0; attempt < 100000 && !ok; ++attempt) {
      const Vec3 x{{uniform(rng), uniform(rng), uniform(rng)}};
      const int ci = static_cast<int>(x[0] / cell), cj = static_cast<int>(x[1] / cell),
                ck = static_cast<int>(x[2] / cell);
      ok = true;
      const int reach = cells >= 3 ? 1 : 0;  // with fewer than 3 cells one cell spans the box
      for (int di = -reach; di <= reach && ok; ++di)
        for (int dj = -reach; dj <= reach && ok; ++dj)
          for (int dk = -reach; dk <= reach && ok; ++dk) {
            auto it = grid.find(key(ci + di, cj + dj, ck + dk));
            if (it == grid.end()) continue;
            for (std::size_t q : it->second) {
              const Vec3 dx = box.minimum_image(x - placed_x[q]);
              const double contact = r + 0.5 * diameter[q];
              if (norm2(dx) < contact * contact) {
                ok = false;
                break;
              }
            }
          }
      if (cells < 3 && ok) {  // tiny boxes: check everything
        for (std::size_t m = 0; m < n && ok; ++m) {
          const std::size_t q = order[m];
          const double contact = r + 0.5 * diameter[q];
          if (norm2(box.minimum_image(x - placed_x[q])) < contact * contact) ok = false;
        }
      }
      if (ok) {
        placed_x[p] = x;
        grid[key(ci, cj, ck)].push_back(p);
      }
    }
    if (!ok)
      throw std::runtime_error("sample: could not place particle " + std::to_string(n) + " of " +
                               std::to_string(order.size()) + "; lower [sample] solid_fraction");
  }
  if (progress) progress(order.size(), order.size());
  for (std::size_t p = 0; p < diameter.size(); ++p)
    out.particles.add_sphere(static_cast<GlobalId>(p + 1), placed_x[p], 0.5 * diameter[p], density);
  return out;
}

void flag_particles_by_type(HostParticles& particles, const std::vector<int>& type, const SampleConfig& sample) {
  for (std::size_t i = 0; i < particles.size() && i < type.size(); ++i) {
    for (int t : sample.frozen_types)
      if (type[i] == t) particles.flags[i] |= particle_flag::frozen;
    for (int t : sample.fixed_rotation_types)
      if (type[i] == t) particles.flags[i] |= particle_flag::fixed_rotation;
  }
}

void compress_affinely(GeneratedSample& sample, double from, double to) {
  const double scale = std::cbrt(from / to);
  PeriodicBox& box = sample.box;
  for (auto& x : sample.particles.position)
    for (int d = 0; d < 3; ++d) x[d] = box.lo[d] + (x[d] - box.lo[d]) * scale;
  for (int d = 0; d < 3; ++d) box.length[d] *= scale;
}

}  // namespace polydem::app
