#include "app/sample.hpp"

#include <algorithm>
#include <cmath>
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

GeneratedSample generate_random_cloud(const SampleConfig& s, double density) {
  std::vector<double> diameter = sample_diameters(s.psd, s.size_ratio, s.d_max, s.particles, s.seed);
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
  for (std::size_t p = 0; p < diameter.size(); ++p)
    out.particles.add_sphere(static_cast<GlobalId>(p + 1), placed_x[p], 0.5 * diameter[p], density);
  return out;
}

}  // namespace polydem::app
