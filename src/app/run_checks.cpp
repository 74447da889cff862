#include "app/run_checks.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

namespace polydem::app {

namespace {
constexpr double pi = 3.14159265358979323846;
}

WorstOverlap worst_overlap(const PeriodicBox& box, const HostParticles& p) {
  WorstOverlap worst;
  const std::size_t n = p.size();
  if (n < 2) return worst;
  const double r_min = *std::min_element(p.radius.begin(), p.radius.end());
  const double r_max = *std::max_element(p.radius.begin(), p.radius.end());
  if (!(r_min > 0.0)) return worst;
  // Level L holds radii in [r_min 2^L, r_min 2^(L+1)); its cells are at least its largest diameter.
  const int levels = std::max(1, static_cast<int>(std::floor(std::log2(r_max / r_min))) + 1);
  std::vector<int> level(n);
  for (std::size_t i = 0; i < n; ++i)
    level[i] = std::min(levels - 1, std::max(0, static_cast<int>(std::floor(std::log2(p.radius[i] / r_min)))));
  struct Grid {
    int cells[3] = {1, 1, 1};
    double r_top = 0.0;  //!< the largest radius of the level
    std::unordered_map<long long, std::vector<std::size_t>> members;
  };
  std::vector<Grid> grids(static_cast<std::size_t>(levels));
  std::vector<Vec3> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = box.wrap(p.position[i]);
    Grid& g = grids[static_cast<std::size_t>(level[i])];
    g.r_top = std::max(g.r_top, p.radius[i]);
  }
  const auto cell_of = [&box](const Grid& g, const Vec3& w, int d) {
    const int c = static_cast<int>(std::floor((w[d] - box.lo[d]) / box.length[d] * g.cells[d]));
    return std::min(g.cells[d] - 1, std::max(0, c));
  };
  const auto key = [](const Grid& g, int a, int b, int c) {
    const auto m = [](int v, int k) { return ((v % k) + k) % k; };
    return (static_cast<long long>(m(a, g.cells[0])) * g.cells[1] + m(b, g.cells[1])) * g.cells[2] + m(c, g.cells[2]);
  };
  for (Grid& g : grids)
    for (int d = 0; d < 3; ++d)
      g.cells[d] = g.r_top > 0.0 ? std::max(1, static_cast<int>(std::min(1e6, box.length[d] / (2.0 * g.r_top)))) : 1;
  for (std::size_t i = 0; i < n; ++i) {
    const Grid& g = grids[static_cast<std::size_t>(level[i])];
    grids[static_cast<std::size_t>(level[i])].members[key(g, cell_of(g, x[i], 0), cell_of(g, x[i], 1), cell_of(g, x[i], 2))]
        .push_back(i);
  }
  const auto test = [&](std::size_t i, std::size_t j) {
    const double contact = p.radius[i] + p.radius[j];
    const Vec3 dx = box.minimum_image(x[i] - x[j]);
    const double d2 = dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2];
    if (d2 >= contact * contact) return;
    const double overlap = contact - std::sqrt(d2);
    const double ratio = overlap / std::min(p.radius[i], p.radius[j]);
    if (ratio > worst.ratio) worst = WorstOverlap{ratio, std::min(p.id[i], p.id[j]), std::max(p.id[i], p.id[j]), overlap};
  };
  // Each particle i looks in its own level (partners j > i) and in every coarser level (all
  // partners): cells there are at least 2 r_top >= r_i + r_j wide, so the 27 around i's cell
  // (every cell when a level has fewer than 3 along an axis) hold every partner.
  for (std::size_t i = 0; i < n; ++i)
    for (int L = level[i]; L < levels; ++L) {
      const Grid& g = grids[static_cast<std::size_t>(L)];
      if (g.members.empty()) continue;
      int lo[3], hi[3];
      for (int d = 0; d < 3; ++d) {
        const int c = cell_of(g, x[i], d);
        if (g.cells[d] < 3) {
          lo[d] = 0;
          hi[d] = g.cells[d] - 1;
        } else {
          lo[d] = c - 1;
          hi[d] = c + 1;
        }
      }
      for (int a = lo[0]; a <= hi[0]; ++a)
        for (int b = lo[1]; b <= hi[1]; ++b)
          for (int c = lo[2]; c <= hi[2]; ++c) {
            const auto it = g.members.find(key(g, a, b, c));
            if (it == g.members.end()) continue;
            for (std::size_t j : it->second)
              if (L != level[i] || j > i) test(i, j);
          }
    }
  return worst;
}

double stable_timestep_limit(double automatic_timestep) { return 10.0 * automatic_timestep; }

double mass_density(const HostParticles& p) {
  double mass = 0.0, volume = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    mass += p.mass[i];
    volume += 4.0 / 3.0 * pi * p.radius[i] * p.radius[i] * p.radius[i];
  }
  return volume > 0.0 ? mass / volume : 0.0;
}

double largest_density_difference(const HostParticles& p, double density) {
  double worst = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double rho = p.mass[i] / (4.0 / 3.0 * pi * p.radius[i] * p.radius[i] * p.radius[i]);
    worst = std::max(worst, std::fabs(rho - density) / density);
  }
  return worst;
}

}  // namespace polydem::app
