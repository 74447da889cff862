// Neighbor search: multi and bin against brute force and a host O(N^2) oracle, on random
// configurations of both PSD families over size ratios 1 to 100, dense and dilute, across the
// periodic boundaries and after a box deformation; the rebuild criterion; the locality order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "protocol/sample.hpp"
#include "core/box.hpp"
#include "core/particles.hpp"
#include "neighbor/multi_level_search.hpp"
#include "neighbor/neighbor_search.hpp"
#include "neighbor/rebuild_criterion.hpp"

namespace polydem::neighbor {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDensity = 2650.0;
using PairSet = std::set<std::pair<GlobalId, GlobalId>>;

struct Config {
  PeriodicBox box;
  HostParticles host;
  double skin = 0.0;
};

struct Case {
  std::string psd;  // "log-linear" or "linear"
  double size_ratio;
  bool dense;
};

std::string case_name(const Case& c) {
  std::ostringstream s;
  s << (c.psd == "linear" ? "linear" : "log") << "_ratio" << c.size_ratio << (c.dense ? "_dense" : "_dilute");
  std::string name = s.str();
  std::replace(name.begin(), name.end(), '.', 'p');
  return name;
}

// A random configuration (overlaps allowed). Dense: the spheres fill a cube at solid fraction
// 0.6, centred on the box corner so that it straddles every periodic boundary (the box is larger
// when twice the largest cut-off demands it). Dilute: uniform over the box at solid fraction 0.05.
// A few diameters are spread log-uniformly over the whole range, so that every level is
// populated even where N = 2000 draws from the PSD would not reach d_max. Some positions are
// left outside the box (unwrapped, as between rebuilds) and some lie exactly on its faces.
Config make_config(const Case& c, int n, std::uint64_t seed, double skin_fraction = 0.1,
                   double box_margin = 2.6) {
  const double d_max = 1e-3, d_min = d_max / c.size_ratio;
  std::vector<double> d = app::sample_diameters(c.psd, c.size_ratio, d_max, n, seed);
  const int spread = std::min(n, 24);
  for (int k = 0; k < spread && c.size_ratio > 1.0; ++k)
    d[static_cast<std::size_t>(k)] = d_min * std::pow(c.size_ratio, static_cast<double>(k) / (spread - 1));
  double solid = 0.0;
  for (double x : d) solid += kPi / 6.0 * x * x * x;

  Config cfg;
  cfg.skin = skin_fraction * d_min;
  const double fraction = c.dense ? 0.6 : 0.05;
  const double fill = std::cbrt(solid / fraction);
  const double side = std::max(fill, box_margin * (d_max + cfg.skin));
  cfg.box.lo = Vec3{{-0.3 * side, 0.1 * side, 0.0}};
  cfg.box.length = Vec3{{side, 1.1 * side, 0.95 * side}};

  std::mt19937_64 rng(seed * 7919 + 13);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    Vec3 x;
    for (int a = 0; a < 3; ++a) {
      const double t = u(rng);
      x[a] = c.dense ? cfg.box.lo[a] + (t - 0.5) * std::min(fill, cfg.box.length[a])
                     : cfg.box.lo[a] + t * cfg.box.length[a];
    }
    if (i % 3 == 0) x = cfg.box.wrap(x);                   // a third wrapped, the rest as drawn
    if (i % 97 == 1) x[i % 3] = cfg.box.lo[i % 3];          // on a lower face
    if (i % 97 == 2) x[i % 3] = cfg.box.hi(i % 3);          // on an upper face (outside [lo, hi))
    if (i % 97 == 3) x[i % 3] = cfg.box.hi(i % 3) + 0.25 * cfg.box.length[i % 3];  // well outside
    cfg.host.add_sphere(1000 + 3 * i, x, 0.5 * d[static_cast<std::size_t>(i)], kDensity);
  }
  return cfg;
}

PairSet oracle_pairs(const Config& cfg, double extra) {
  PairSet pairs;
  const auto& h = cfg.host;
  for (std::size_t i = 0; i < h.size(); ++i)
    for (std::size_t j = i + 1; j < h.size(); ++j) {
      const double cut = h.radius[i] + h.radius[j] + extra;
      if (norm2(cfg.box.minimum_image(h.position[i] - h.position[j])) < cut * cut)
        pairs.insert({std::min(h.id[i], h.id[j]), std::max(h.id[i], h.id[j])});
    }
  return pairs;
}

//! The list as global-id pairs; counts entries stored twice (or a particle paired with itself).
PairSet list_pairs(const NeighborList& list, const Particles& particles, int* duplicates) {
  auto offsets = Kokkos::create_mirror_view_and_copy(HostSpace(), list.offsets);
  auto neighbors = Kokkos::create_mirror_view_and_copy(HostSpace(), list.neighbors);
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), particles.id);
  PairSet pairs;
  *duplicates = 0;
  for (int i = 0; i < list.count; ++i)
    for (int s = offsets(i); s < offsets(i + 1); ++s) {
      const int j = neighbors(s);
      if (j == i || !pairs.insert({std::min(id(i), id(j)), std::max(id(i), id(j))}).second) ++*duplicates;
    }
  return pairs;
}

void expect_search_matches(NeighborSearch& search, const Particles& particles, const Config& cfg,
                           const PairSet& expected, const std::string& what) {
  NeighborList list;
  search.build(particles, cfg.box, cfg.skin, list);
  int duplicates = 0;
  const PairSet found = list_pairs(list, particles, &duplicates);
  EXPECT_EQ(duplicates, 0) << what;
  EXPECT_EQ(list.count, particles.size()) << what;
  EXPECT_DOUBLE_EQ(list.cutoff_skin, cfg.skin) << what;
  EXPECT_EQ(static_cast<long long>(list.pairs()), search.stats().pairs) << what;
  std::vector<std::pair<GlobalId, GlobalId>> missing, extra;
  std::set_difference(expected.begin(), expected.end(), found.begin(), found.end(), std::back_inserter(missing));
  std::set_difference(found.begin(), found.end(), expected.begin(), expected.end(), std::back_inserter(extra));
  EXPECT_TRUE(missing.empty()) << what << ": " << missing.size() << " pairs missing, first (" 
                               << (missing.empty() ? 0 : missing[0].first) << ", "
                               << (missing.empty() ? 0 : missing[0].second) << ")";
  EXPECT_TRUE(extra.empty()) << what << ": " << extra.size() << " pairs too many";
  EXPECT_GE(search.stats().candidates, search.stats().pairs) << what;
  EXPECT_GT(search.stats().memory_bytes, 0u) << what;
}

//! Every search (brute, bin, multi automatic / 1 to 4 levels / explicit boundaries) on cfg.
void expect_all_searches_match(const Config& cfg, const Particles& particles, const std::string& what) {
  const PairSet expected = oracle_pairs(cfg, cfg.skin);
  ASSERT_FALSE(expected.empty()) << what;
  expect_search_matches(*make_neighbor_search("brute"), particles, cfg, expected, what + " brute");
  expect_search_matches(*make_neighbor_search("bin"), particles, cfg, expected, what + " bin");
  expect_search_matches(*make_neighbor_search("multi", 0), particles, cfg, expected, what + " multi auto");
  for (int levels = 1; levels <= 4; ++levels)
    expect_search_matches(*make_neighbor_search("multi", levels), particles, cfg, expected,
                          what + " multi " + std::to_string(levels) + " levels");
  double d_max = 0.0, d_min = 1e300;
  for (double r : cfg.host.radius) d_max = std::max(d_max, 2 * r), d_min = std::min(d_min, 2 * r);
  LevelSpec explicit_bounds;
  explicit_bounds.upper_diameters = {d_min * 1.5, std::sqrt(d_min * d_max)};
  expect_search_matches(*make_neighbor_search("multi", explicit_bounds), particles, cfg, expected,
                        what + " multi explicit boundaries");
  // Sub-cells (half-size cells, stencil two cells deep) wherever the grid allows them, and
  // full-size cells everywhere, whatever the automatic choice would take.
  for (int subdivision : {1, 2})
    for (int levels : {1, 3}) {
      LevelSpec spec;
      spec.count = levels;
      spec.subdivision = subdivision;
      expect_search_matches(*make_neighbor_search("multi", spec), particles, cfg, expected,
                            what + " multi " + std::to_string(levels) + " levels subdivision " +
                                std::to_string(subdivision));
    }
}

class NeighborSearchCase : public ::testing::TestWithParam<Case> {};

TEST_P(NeighborSearchCase, MultiAndBinReturnTheBruteForcePairSet) {
  const Case c = GetParam();
  const Config cfg = make_config(c, 2000, 17 + static_cast<std::uint64_t>(c.size_ratio));
  Particles particles;
  particles.copy_from_host(cfg.host);
  expect_all_searches_match(cfg, particles, case_name(c));
}

TEST_P(NeighborSearchCase, MultiAndBinReturnTheBruteForcePairSetAfterBoxDeformation) {
  const Case c = GetParam();
  Config cfg = make_config(c, 1500, 5 + static_cast<std::uint64_t>(c.size_ratio));
  Particles particles;
  particles.copy_from_host(cfg.host);
  // Compress x, stretch y and z (strain about −0.15, 0.1, 0.05), positions carried affinely.
  PeriodicBox before = cfg.box;
  before.strain_rate = Vec3{{-0.3, 0.2, 0.1}};
  const PeriodicBox after = deformed(before, 0.5);
  remap_positions_affine(before, after, particles.position, particles.size());
  cfg.box = after;
  cfg.host = particles.copy_to_host();
  expect_all_searches_match(cfg, particles, case_name(c) + " deformed");
}

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (const char* psd : {"log-linear", "linear"})
    for (double ratio : {1.0, 1.2, 5.0, 20.0, 100.0})
      for (bool dense : {true, false}) cases.push_back({psd, ratio, dense});
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Configurations, NeighborSearchCase, ::testing::ValuesIn(all_cases()),
                         [](const ::testing::TestParamInfo<Case>& info) { return case_name(info.param); });

TEST(NeighborSearch, LargeSkinAndFewCellsAlongEverySide) {
  // A skin of half d_min and a box of just over twice the largest cut-off: the top level's grid
  // has 2 cells per side, where the stencil offsets −1 and +1 coincide.
  const Config cfg = make_config({"log-linear", 5.0, true}, 1200, 3, 0.5, 2.01);
  Particles particles;
  particles.copy_from_host(cfg.host);
  expect_all_searches_match(cfg, particles, "large skin, small box");
}

TEST(NeighborSearch, SubCellsWhereRequestedAndNeverForBin) {
  // Dense, size ratio 10, one level: the grid is crowded (many particles per full-size cell), so
  // the automatic choice and subdivision 2 take half-size cells; "bin" keeps cells no smaller
  // than the largest cut-off. All return the brute-force pair set (expect_all_searches_match).
  const Config cfg = make_config({"log-linear", 10.0, true}, 4000, 12);
  Particles particles;
  particles.copy_from_host(cfg.host);
  const PairSet expected = oracle_pairs(cfg, cfg.skin);
  for (int subdivision : {0, 1, 2}) {
    LevelSpec spec;
    spec.count = 1;
    spec.subdivision = subdivision;
    MultiLevelSearch search(spec, "multi");
    expect_search_matches(search, particles, cfg, expected, "subdivision " + std::to_string(subdivision));
    const auto levels = search.level_summaries();
    ASSERT_EQ(levels.size(), 1u);
    EXPECT_EQ(levels[0].subdivision, subdivision == 1 ? 1 : 2) << subdivision;
    EXPECT_GE(levels[0].cell_length[0] * levels[0].subdivision, levels[0].upper_size * (1.0 - 1e-12));
  }
  auto searched = make_neighbor_search("bin");
  NeighborList list;
  searched->build(particles, cfg.box, cfg.skin, list);
  std::ostringstream table;
  searched->print_levels(table);
  EXPECT_NE(table.str().find(" 1\n"), std::string::npos) << table.str();
}

TEST(NeighborSearch, BinIsTheTextbookLinkCellAndMultiPrunesIt) {
  // "bin" is the baseline of the speed targets: every particle of the home cell and the
  // 13 forward cells is a candidate. Count those independently (cells of the grid it reports,
  // particles binned here): sum over cells c of n_c (n_c - 1) / 2 + n_c * n_c' over the 13
  // forward neighbours c'. The pruned one grid ("multi", 1 level, full-size cells) finds the
  // same pairs from fewer candidates.
  const Config cfg = make_config({"log-linear", 10.0, true}, 4000, 21, 0.1, 4.5);  // 4 cells a side
  Particles particles;
  particles.copy_from_host(cfg.host);
  auto bin = make_neighbor_search("bin");
  const PairSet expected = oracle_pairs(cfg, cfg.skin);
  expect_search_matches(*bin, particles, cfg, expected, "bin");
  const auto levels = dynamic_cast<MultiLevelSearch&>(*bin).level_summaries();
  ASSERT_EQ(levels.size(), 1u);
  const LevelSummary& grid = levels[0];
  ASSERT_EQ(grid.subdivision, 1);
  ASSERT_TRUE(grid.dense);
  long long n[3];
  for (int d = 0; d < 3; ++d) {
    n[d] = grid.cells[d];
    ASSERT_GE(n[d], 3) << "the 27 neighbours must be distinct cells";
    EXPECT_GE(grid.cell_length[d], grid.upper_size * (1.0 - 1e-12));
  }
  std::vector<long long> occupancy(static_cast<std::size_t>(n[0] * n[1] * n[2]), 0);
  auto cell_of = [&](long long c[3]) { return (c[2] * n[1] + c[1]) * n[0] + c[0]; };
  for (std::size_t i = 0; i < cfg.host.size(); ++i) {
    const Vec3 x = cfg.box.wrap(cfg.host.position[i]);
    long long c[3];
    for (int d = 0; d < 3; ++d) {
      c[d] = static_cast<long long>(std::floor((x[d] - cfg.box.lo[d]) / (cfg.box.length[d] / n[d])));
      c[d] = std::min(std::max(c[d], 0LL), n[d] - 1);
    }
    ++occupancy[static_cast<std::size_t>(cell_of(c))];
  }
  long long textbook = 0;
  for (long long z = 0; z < n[2]; ++z)
    for (long long y = 0; y < n[1]; ++y)
      for (long long x = 0; x < n[0]; ++x) {
        long long home[3] = {x, y, z};
        const long long nc = occupancy[static_cast<std::size_t>(cell_of(home))];
        textbook += nc * (nc - 1) / 2;
        for (int dz = 0; dz <= 1; ++dz)
          for (int dy = dz == 0 ? 0 : -1; dy <= 1; ++dy)
            for (int dx = (dz == 0 && dy == 0) ? 1 : -1; dx <= 1; ++dx) {
              long long c[3] = {(x + dx + n[0]) % n[0], (y + dy + n[1]) % n[1], (z + dz + n[2]) % n[2]};
              textbook += nc * occupancy[static_cast<std::size_t>(cell_of(c))];
            }
      }
  EXPECT_EQ(bin->stats().candidates, textbook);

  LevelSpec pruned;
  pruned.count = 1;
  pruned.subdivision = 1;
  MultiLevelSearch one_grid(pruned, "multi");
  expect_search_matches(one_grid, particles, cfg, expected, "pruned one grid");
  EXPECT_LT(one_grid.stats().candidates, bin->stats().candidates / 2) << "pruning cut too little";
}

TEST(NeighborSearch, CrossLevelListsFindTheBruteForcePairSet) {
  // The coarse levels' stencils listed per cell (cross_level_lists.hpp) against brute force and
  // against walking them, on grids with 3 or more cells a side and on grids of 2 cells a side
  // (deduplicated offsets), dense and dilute, with particles across the periodic boundaries.
  int listed_full = 0, listed_few = 0;
  struct Setup {
    Case c;
    int n;
    std::uint64_t seed;
    double skin_fraction, box_margin;
  };
  for (const Setup& s : {Setup{{"log-linear", 20.0, true}, 3000, 31, 0.1, 2.6},
                         Setup{{"log-linear", 100.0, true}, 3000, 32, 0.1, 2.6},
                         Setup{{"linear", 5.0, false}, 2000, 33, 0.1, 2.6},
                         Setup{{"log-linear", 5.0, true}, 1200, 34, 0.5, 2.01}}) {
    const Config cfg = make_config(s.c, s.n, s.seed, s.skin_fraction, s.box_margin);
    Particles particles;
    particles.copy_from_host(cfg.host);
    const PairSet expected = oracle_pairs(cfg, cfg.skin);
    for (int count = 2; count <= 4; ++count)
      for (bool lists : {true, false}) {
        LevelSpec spec;
        spec.count = count;
        spec.cross_level_lists = lists;
        MultiLevelSearch search(spec, "multi");
        const std::string what = case_name(s.c) + " levels " + std::to_string(count) + (lists ? " listed" : " walked");
        expect_search_matches(search, particles, cfg, expected, what);
        for (const LevelSummary& level : search.level_summaries()) {
          if (!lists) EXPECT_EQ(level.listed_entries, 0) << what;
          if (level.listed_entries == 0) continue;
          const bool few = level.cells[0] < 3 || level.cells[1] < 3 || level.cells[2] < 3;
          ++(few ? listed_few : listed_full);
        }
      }
  }
  EXPECT_GT(listed_full, 0) << "no level was listed on a grid of 3 or more cells a side";
  EXPECT_GT(listed_few, 0) << "no level was listed on a grid with a side of under 3 cells";
}

TEST(NeighborSearch, LevelsAreLogSpacedAndReported) {
  const Config cfg = make_config({"log-linear", 100.0, true}, 3000, 4);
  Particles particles;
  particles.copy_from_host(cfg.host);
  MultiLevelSearch search(LevelSpec{3, {}}, "multi");
  NeighborList list;
  search.build(particles, cfg.box, cfg.skin, list);
  const auto levels = search.level_summaries();
  ASSERT_EQ(levels.size(), 3u);
  int total = 0;
  for (std::size_t L = 0; L < levels.size(); ++L) {
    total += levels[L].particles;
    EXPECT_GT(levels[L].particles, 0);
    if (L > 0) EXPECT_NEAR(levels[L].upper_size / levels[L - 1].upper_size, std::cbrt(100.0 * 1.001 / 1.1), 0.3);
    // Cells at least the level's largest interaction size, at most its boundary plus rounding.
    EXPECT_LE(levels[L].cell_length[0], 2.0 * levels[L].upper_size);
  }
  EXPECT_EQ(total, particles.size());
  // Particles' levels follow their sizes: the smallest diameter is at level 0, the largest at 2.
  auto level = Kokkos::create_mirror_view_and_copy(HostSpace(), search.particle_levels());
  const auto& r = cfg.host.radius;
  const auto smallest = std::min_element(r.begin(), r.end()) - r.begin();
  const auto largest = std::max_element(r.begin(), r.end()) - r.begin();
  EXPECT_EQ(level(smallest), 0);
  EXPECT_EQ(level(largest), 2);
  for (const auto& row : levels) EXPECT_TRUE(row.subdivision == 1 || row.subdivision == 2);
  std::ostringstream table;
  search.print_levels(table);
  EXPECT_NE(table.str().find("hashed"), std::string::npos) << table.str();  // the fines' grid
  EXPECT_NE(table.str().find("dense"), std::string::npos) << table.str();
}

TEST(NeighborSearch, AutomaticLevelCountIsDeterministicAndCostBased) {
  const Config cfg = make_config({"log-linear", 20.0, true}, 2000, 8);
  Particles particles;
  particles.copy_from_host(cfg.host);
  MultiLevelSearch search(LevelSpec{}, "multi");
  NeighborList list;
  search.build(particles, cfg.box, cfg.skin, list);
  const auto timings = search.automatic_costs();
  ASSERT_GE(timings.size(), 2u);
  // The descent from the most levels tries at least the two largest counts, and records them.
  EXPECT_GT(timings[timings.size() - 1], 0.0);
  EXPECT_GT(timings[timings.size() - 2], 0.0);
  // The same input gives the same choice: a fresh search on the same particles agrees exactly.
  MultiLevelSearch again(LevelSpec{}, "multi");
  NeighborList list2;
  again.build(particles, cfg.box, cfg.skin, list2);
  EXPECT_EQ(again.automatic_costs(), timings);
  EXPECT_GE(search.stats().levels, 1);
  EXPECT_LE(search.stats().levels, MultiLevelSearch::kAutoMaxLevels);
  const int chosen = search.stats().levels;
  search.build(particles, cfg.box, cfg.skin, list);  // the choice is kept
  EXPECT_EQ(search.stats().levels, chosen);
  EXPECT_EQ(search.stats().builds, 2);
}

TEST(NeighborSearch, MemoryStaysBoundedAtLargeSizeRatio) {
  // Dilute, size ratio 100: a dense grid of the smallest level would have (side / d_min)^3 cells.
  const Config cfg = make_config({"log-linear", 100.0, false}, 3000, 9);
  Particles particles;
  particles.copy_from_host(cfg.host);
  for (const char* method : {"multi", "bin"}) {
    auto search = make_neighbor_search(method, 4);
    NeighborList list;
    search->build(particles, cfg.box, cfg.skin, list);
    const double dense_cells = cfg.box.volume() / std::pow(1e-3 / 100.0 * 1.1, 3);
    EXPECT_GT(dense_cells, 1e7);
    const double bytes_per_particle = static_cast<double>(search->stats().memory_bytes) / particles.size();
    EXPECT_LT(bytes_per_particle, 200.0 + 8.0 * search->stats().pairs / particles.size()) << method;
  }
}

TEST(NeighborSearch, LocalityOrderSortsByLevelThenCellAndKeepsThePairs) {
  const Config cfg = make_config({"linear", 20.0, true}, 2000, 11);
  Particles particles;
  particles.copy_from_host(cfg.host);
  const PairSet expected = oracle_pairs(cfg, cfg.skin);
  MultiLevelSearch search(LevelSpec{3, {}}, "multi");
  const auto order = search.locality_order(particles, cfg.box, cfg.skin);
  auto order_host = Kokkos::create_mirror_view_and_copy(HostSpace(), order);
  std::vector<int> sorted(order_host.data(), order_host.data() + order_host.extent(0));
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < particles.size(); ++i) ASSERT_EQ(sorted[static_cast<std::size_t>(i)], i);

  permute(particles, order);
  // Levels now ascend with the index, and ordering the ordered set again changes nothing.
  const auto again = search.locality_order(particles, cfg.box, cfg.skin);
  auto again_host = Kokkos::create_mirror_view_and_copy(HostSpace(), again);
  auto level = Kokkos::create_mirror_view_and_copy(HostSpace(), search.particle_levels());
  for (int i = 0; i < particles.size(); ++i) {
    EXPECT_EQ(again_host(i), i);
    if (i > 0) EXPECT_LE(level(i - 1), level(i));
  }
  Config permuted = cfg;
  permuted.host = particles.copy_to_host();
  expect_search_matches(search, particles, permuted, expected, "after locality order");
}

TEST(NeighborSearch, BoxUnderTwiceTheLargestCutoffIsRejected) {
  Config cfg = make_config({"log-linear", 5.0, true}, 300, 2);
  cfg.box.length[1] = 1.9 * (1e-3 + cfg.skin);
  Particles particles;
  particles.copy_from_host(cfg.host);
  for (const char* method : {"multi", "bin", "brute"}) {
    NeighborList list;
    EXPECT_THROW(make_neighbor_search(method, 2)->build(particles, cfg.box, cfg.skin, list), std::runtime_error);
  }
  EXPECT_THROW(make_neighbor_search("octree"), std::invalid_argument);
}

TEST(NeighborSearch, EmptyParticleSetGivesEmptyList) {
  Particles particles(0);
  NeighborList list;
  make_neighbor_search("multi")->build(particles, PeriodicBox{}, 1e-4, list);
  EXPECT_EQ(list.count, 0);
  EXPECT_EQ(list.pairs(), 0);
}

// ---- Rebuild criterion ----------------------------------------------------------------------

//! Moves every particle by a random vector of length below `limit` (host round trip).
void jiggle(Particles& particles, double limit, std::uint64_t seed) {
  HostParticles h = particles.copy_to_host();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (auto& x : h.position) {
    Vec3 dir{{g(rng), g(rng), g(rng)}};
    const double len = std::sqrt(norm2(dir));
    x = x + (limit * u(rng) / len) * dir;
  }
  particles.copy_from_host(h);
}

//! Contacts (distance < r_i + r_j) that the list does not hold.
int missing_contacts(const NeighborList& list, const Particles& particles, const PeriodicBox& box) {
  Config now;
  now.box = box;
  now.host = particles.copy_to_host();
  const PairSet contacts = oracle_pairs(now, 0.0);
  int duplicates = 0;
  const PairSet listed = list_pairs(list, particles, &duplicates);
  int missing = 0;
  for (const auto& p : contacts) missing += listed.count(p) ? 0 : 1;
  return missing;
}

TEST(RebuildCriterion, MovesUnderHalfTheSkinMissNoContact) {
  for (double ratio : {1.0, 5.0, 20.0}) {
    const Config cfg = make_config({"log-linear", ratio, true}, 2000, 21, 0.3);
    Particles particles;
    particles.copy_from_host(cfg.host);
    auto search = make_neighbor_search("multi", 3);
    NeighborList list;
    search->build(particles, cfg.box, cfg.skin, list);
    RebuildCriterion criterion;
    criterion.record_build(particles, cfg.box, cfg.skin);
    for (int round = 0; round < 3; ++round) {
      jiggle(particles, 0.999 * 0.5 * cfg.skin / 3.0, 100 + round);  // three rounds add up under skin/2
      const RebuildCheck check = criterion.check(particles, cfg.box);
      EXPECT_FALSE(check.rebuild) << "ratio " << ratio << " max displacement " << check.max_displacement;
      EXPECT_LT(check.max_displacement, 0.5 * cfg.skin);
      EXPECT_EQ(missing_contacts(list, particles, cfg.box), 0) << "ratio " << ratio << " round " << round;
    }
  }
}

TEST(RebuildCriterion, CompressionWithinTheBudgetMissesNoContact) {
  const Config cfg = make_config({"linear", 5.0, true}, 2000, 23, 0.4);
  Particles particles;
  particles.copy_from_host(cfg.host);
  auto search = make_neighbor_search("multi", 2);
  NeighborList list;
  search->build(particles, cfg.box, cfg.skin, list);
  RebuildCriterion criterion;
  criterion.record_build(particles, cfg.box, cfg.skin);

  // Isotropic compression that spends about half the skin, then moves that spend most of the rest.
  const double cutoff = largest_cutoff(particles, cfg.skin);
  PeriodicBox before = cfg.box;
  const double stretch = 1.0 - 0.5 * cfg.skin / cutoff;
  before.strain_rate = Vec3{{std::log(stretch), std::log(stretch), std::log(stretch)}};
  const PeriodicBox after = deformed(before, 1.0);
  remap_positions_affine(before, after, particles.position, particles.size());
  jiggle(particles, 0.2 * cfg.skin, 5);
  const RebuildCheck check = criterion.check(particles, after);
  EXPECT_NEAR(check.strain_closure, 0.5 * cfg.skin, 1e-3 * cfg.skin);
  EXPECT_LT(check.max_displacement, 0.2 * cfg.skin * (1 + 1e-9));
  EXPECT_FALSE(check.rebuild);
  EXPECT_EQ(missing_contacts(list, particles, after), 0);

  // Compressing further exhausts the skin.
  PeriodicBox more = after;
  more.strain_rate = Vec3{{-0.1 * cfg.skin / cutoff, 0.0, 0.0}};
  EXPECT_TRUE(criterion.needs_rebuild(particles, deformed(more, 1.0)));
}

TEST(RebuildCriterion, TheDriftBoundRebuildsAtTheMeasuredStepsWithFewerReads) {
  // Steps of random drifts and box strains, as a run makes them: the criterion told each step's
  // largest drift must rebuild exactly when the one that measures every step does.
  const Config cfg = make_config({"log-linear", 5.0, true}, 1000, 31, 0.3);
  Particles particles;
  particles.copy_from_host(cfg.host);
  RebuildCriterion bounded, measuring;
  bounded.record_build(particles, cfg.box, cfg.skin);
  measuring.record_build(particles, cfg.box, cfg.skin);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  PeriodicBox box = cfg.box;
  const int steps = 600;
  int rebuilds = 0;
  std::vector<Vec3> heading(particles.size());  // each particle keeps its direction, mostly
  for (auto& e : heading) {
    e = Vec3{{g(rng), g(rng), g(rng)}};
    e = (u(rng) / std::sqrt(norm2(e))) * e;
  }
  for (int step = 0; step < steps; ++step) {
    HostParticles h = particles.copy_to_host();
    const double limit = cfg.skin * 0.01 * u(rng);  // this step's largest drift, at most
    double drift = 0.0;
    for (std::size_t i = 0; i < h.position.size(); ++i) {
      Vec3 wobble{{g(rng), g(rng), g(rng)}};
      wobble = (0.3 / std::sqrt(norm2(wobble))) * wobble;
      const Vec3 move = (limit / 1.3) * (heading[i] + wobble);
      drift = std::max(drift, std::sqrt(norm2(move)));
      h.position[i] = h.position[i] + move;
    }
    particles.copy_from_host(h);
    PeriodicBox before = box;  // shear-like strain: x, y grow, z shrinks
    const double rate = 2e-4 * (u(rng) - 0.3);
    before.strain_rate = Vec3{{rate, 0.5 * rate, -1.5 * rate}};
    box = deformed(before, 1.0);
    remap_positions_affine(before, box, particles.position, particles.size());
    const RebuildCheck a = bounded.check(particles, box, drift);
    const RebuildCheck b = measuring.check(particles, box);
    ASSERT_EQ(a.rebuild, b.rebuild) << "step " << step;
    EXPECT_GE(a.max_displacement, b.max_displacement) << "step " << step;  // a bound, or the same
    if (a.rebuild) {
      ++rebuilds;
      bounded.record_build(particles, box, cfg.skin);
      measuring.record_build(particles, box, cfg.skin);
    }
  }
  EXPECT_GE(rebuilds, 3);
  EXPECT_EQ(measuring.measurements(), steps);
  EXPECT_LT(bounded.measurements(), steps / 2);
  // An unknown drift (infinite) always measures.
  const long long before = bounded.measurements();
  EXPECT_EQ(bounded.check(particles, box).rebuild, measuring.check(particles, box).rebuild);
  EXPECT_EQ(bounded.measurements(), before + 1);
}

TEST(RebuildCriterion, FiresOnALargeMoveOrANewParticleCount) {
  const Config cfg = make_config({"log-linear", 5.0, false}, 500, 29);
  Particles particles;
  particles.copy_from_host(cfg.host);
  RebuildCriterion criterion;
  EXPECT_TRUE(criterion.needs_rebuild(particles, cfg.box));  // never built
  criterion.record_build(particles, cfg.box, cfg.skin);
  EXPECT_FALSE(criterion.needs_rebuild(particles, cfg.box));
  // Stretching the box (positions carried affinely) costs nothing.
  PeriodicBox before = cfg.box;
  before.strain_rate = Vec3{{0.05, 0.0, 0.02}};
  const PeriodicBox stretched = deformed(before, 1.0);
  Particles carried;
  carried.copy_from_host(cfg.host);
  remap_positions_affine(before, stretched, carried.position, carried.size());
  EXPECT_FALSE(criterion.needs_rebuild(carried, stretched));
  // One particle moved by 0.51 skin, across the periodic boundary.
  HostParticles h = cfg.host;
  h.position[7][0] += 0.51 * cfg.skin + cfg.box.length[0];
  particles.copy_from_host(h);
  const RebuildCheck check = criterion.check(particles, cfg.box);
  EXPECT_TRUE(check.rebuild);
  EXPECT_NEAR(check.max_displacement, 0.51 * cfg.skin, 1e-6 * cfg.skin);
  h.resize(h.size() - 1);
  particles.copy_from_host(h);
  EXPECT_TRUE(criterion.needs_rebuild(particles, cfg.box));
  EXPECT_EQ(criterion.builds(), 1);
}

}  // namespace
}  // namespace polydem::neighbor
