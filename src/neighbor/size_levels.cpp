#include "neighbor/size_levels.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace polydem::neighbor {

SizeLevels log_spaced_levels(double s_min, double s_max, int count) {
  if (count < 1 || count > kMaxLevels)
    throw std::invalid_argument("neighbor: level count must be in [1, " + std::to_string(kMaxLevels) + "]");
  SizeLevels levels;
  const double ratio = s_max / s_min;
  for (int L = 0; L < count; ++L)
    levels.upper_size.push_back(s_min * std::pow(ratio, static_cast<double>(L + 1) / count));
  levels.upper_size.back() = s_max;  // exact, whatever pow() rounds to
  return levels;
}

SizeLevels levels_from_diameters(const std::vector<double>& upper_diameters, double skin, double s_max) {
  SizeLevels levels;
  for (double d : upper_diameters) {
    const double s = d + skin;
    if (!levels.upper_size.empty() && s <= levels.upper_size.back())
      throw std::invalid_argument("neighbor: level boundaries must be strictly ascending");
    levels.upper_size.push_back(s);
    if (s >= s_max) break;  // no particle above this boundary: further levels would stay empty
  }
  if (levels.upper_size.empty() || levels.upper_size.back() < s_max) levels.upper_size.push_back(s_max);
  if (levels.count() > kMaxLevels)
    throw std::invalid_argument("neighbor: at most " + std::to_string(kMaxLevels) + " levels");
  return levels;
}

void print_levels(std::ostream& out, const std::vector<LevelSummary>& levels) {
  out << "level  upper s (m)   particles  cell (m)      cells (x y z)            storage         listed     sub\n";
  char line[256];
  for (std::size_t L = 0; L < levels.size(); ++L) {
    const LevelSummary& s = levels[L];
    std::snprintf(line, sizeof line, "%5zu  %-12.5g  %9d  %-12.5g  %7lld %7lld %7lld  %-6s %-8lld %-10lld %d\n", L,
                  s.upper_size, s.particles, s.cell_length[0], s.cells[0], s.cells[1], s.cells[2],
                  s.dense ? "dense" : "hashed", s.buckets, s.listed_entries, s.subdivision);
    out << line;
  }
}

}  // namespace polydem::neighbor
