// Ghost-exchange benchmark (domain decomposition): multi-halo versus single-halo ghosts on a dense
// random polydisperse packing, on the MPI ranks it is started with.
//
//   mpirun -np P build/perf/ghost_bench [--ratios 5,10,20] [--particles N | --box-dmax 6]
//       [--steps 50] [--repeats 5] [--warmup 10] [--mode both|multi|single]
//       [--dynamics both|free|frozen] [--phi 0.55] [--cloud-phi 0.45] [--skin 0.1]
//       [--grid px,py,pz] [--seed 1] [--csv FILE] [--per-rank 0|1] [--library-cloud 0|1]
//
// Every rank generates the same sample (log-linear PSD: equal solid volume per log-diameter bin,
// diameters from app::sample_diameters; a non-touching random cloud at --cloud-phi compressed
// affinely to --phi, so overlaps appear and the time step is a fifth of the automatic one) and
// keeps the particles its subdomain owns (Decomposition::owner_of), as tests/test_mpi_domain.cpp
// does. For each size ratio and halo mode it reports, per rank and as max / mean over ranks, the
// ghosts after the first neighbor build and the messages (stages) and bytes one forward
// communication sends, and the step time: median over --repeats blocks of --steps steps after
// --warmup steps, the two modes' blocks interleaved so that both see the same machine load.
// Step-time ratios are medians of the per-block ratios (measured side by side). One rank: no
// messages and no ghosts (both modes are the same code path).
//
// Dynamics: "free" integrates the packing as it is; it starts with overlaps, expands and the
// lists are rebuilt every few steps (counted in the table), so its step includes migrate,
// borders and the neighbor build. "frozen" holds every particle at rest (particle_flag::frozen):
// no motion, no rebuild, so the timed step is the steady part alone (forward communication, pair
// forces, reverse communication, integration).
//
// Particle count: --particles N fixes it for every ratio; otherwise (the default) it is chosen per
// ratio so that the cubic box is at least --box-dmax largest diameters wide, and at least
// --min-particles (20000). At a fixed count the box shrinks quickly with the size ratio (20000 at
// ratio 20 and phi 0.55 is a box of 2.8 d_max, where every particle would be a single-halo ghost).
#include <Kokkos_Core.hpp>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "run/contact_module.hpp"
#include "protocol/sample.hpp"
#include "run/simulation.hpp"
#include "comm/decomposition.hpp"
#include "comm/distribute.hpp"
#include "comm/ghost_exchange.hpp"
#include "physics/hertz_mindlin.hpp"
#include "physics/material.hpp"
#include "bench_options.hpp"

using namespace polydem;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDensity = 2650.0;
constexpr double kDMax = 1e-3;

struct Options {
  std::vector<double> ratios{5.0, 10.0, 20.0};
  long long particles = 0;  // 0: chosen per ratio from box_dmax
  double box_dmax = 6.0;
  long long min_particles = 20000;
  int steps = 50, repeats = 5, warmup = 10;
  std::string mode = "both";
  std::string dynamics = "both";
  double phi = 0.55;
  double cloud_phi = 0.45;
  double skin = 0.1;  // fraction of d_min
  std::array<int, 3> grid{{0, 0, 0}};
  std::uint64_t seed = 1;
  std::string csv;
  int per_rank = -1;  // -1: per-rank rows when ranks <= 8
  bool library_cloud = false;
};

using bench::parse_list;

void usage() {
  std::printf(
      "ghost_bench [--ratios 5,10,20 | --ratio R] [--particles N | --box-dmax B] [--min-particles N]\n"
      "            [--steps S] [--repeats K] [--warmup W] [--mode both|multi|single]\n"
      "            [--dynamics both|free|frozen] [--phi 0.55] [--cloud-phi 0.45] [--skin F (of d_min)]\n"
      "            [--grid px,py,pz] [--seed S] [--csv FILE] [--per-rank 0|1] [--library-cloud 0|1]\n");
}

Options parse(int argc, char** argv) {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string key = argv[a];
    if (key == "--help" || key == "-h") {
      usage();
      std::exit(0);
    }
    if (key.rfind("--kokkos", 0) == 0) continue;  // Kokkos' own options
    if (a + 1 >= argc) throw std::invalid_argument("missing value after " + key);
    const std::string value = argv[++a];
    if (key == "--ratios" || key == "--ratio") o.ratios = parse_list(value);
    else if (key == "--particles" || key == "--n") o.particles = std::stoll(value);
    else if (key == "--box-dmax") o.box_dmax = std::stod(value);
    else if (key == "--min-particles") o.min_particles = std::stoll(value);
    else if (key == "--steps") o.steps = std::stoi(value);
    else if (key == "--repeats") o.repeats = std::stoi(value);
    else if (key == "--warmup") o.warmup = std::stoi(value);
    else if (key == "--mode") o.mode = value;
    else if (key == "--dynamics") o.dynamics = value;
    else if (key == "--phi") o.phi = std::stod(value);
    else if (key == "--cloud-phi") o.cloud_phi = std::stod(value);
    else if (key == "--skin") o.skin = std::stod(value);
    else if (key == "--seed") o.seed = std::stoull(value);
    else if (key == "--csv") o.csv = value;
    else if (key == "--per-rank") o.per_rank = std::stoi(value);
    else if (key == "--library-cloud") o.library_cloud = std::stoi(value) != 0;
    else if (key == "--grid") {
      const auto g = parse_list(value);
      if (g.size() != 3) throw std::invalid_argument("--grid wants px,py,pz");
      for (int d = 0; d < 3; ++d) o.grid[d] = static_cast<int>(g[d]);
    } else {
      throw std::invalid_argument("unknown option " + key + " (--help lists them)");
    }
  }
  if (o.mode != "both" && o.mode != "multi" && o.mode != "single")
    throw std::invalid_argument("--mode must be both, multi or single");
  if (o.dynamics != "both" && o.dynamics != "free" && o.dynamics != "frozen")
    throw std::invalid_argument("--dynamics must be both, free or frozen");
  if (o.steps < 1 || o.repeats < 1 || o.warmup < 0) throw std::invalid_argument("--steps, --repeats must be positive");
  if (!(o.cloud_phi > 0.0 && o.cloud_phi <= o.phi)) throw std::invalid_argument("--cloud-phi must be in (0, phi]");
  return o;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

//! Particles for a box of at least box_dmax · d_max at solid fraction phi (from the mean d³ of
//! the PSD, estimated on a large sample of diameters).
long long particles_for_box(const Options& o, double ratio) {
  const std::vector<double> d = app::sample_diameters("log-linear", ratio, kDMax, 200000, o.seed);
  double mean_d3 = 0.0;
  for (double x : d) mean_d3 += x * x * x;
  mean_d3 /= static_cast<double>(d.size());
  const double box = o.box_dmax * kDMax;
  const double n = box * box * box * o.phi / (kPi / 6.0 * mean_d3);
  return std::max(o.min_particles, static_cast<long long>(std::ceil(n)));
}

//! Random sequential addition, largest first, of the diameters `diameter` into a cubic periodic
//! box at solid fraction `cloud_phi` (no two spheres overlap). The same construction as
//! app::generate_random_cloud, but with a fine grid (cells of ~2 d_min; a sphere is listed in
//! every cell its bounding cube touches), so that a trial checks a handful of spheres at any
//! size ratio: the library's one grid of d_max cells makes ratio 20 at 2e5 spheres take minutes.
app::GeneratedSample rsa_cloud(const std::vector<double>& diameter, double cloud_phi, std::uint64_t seed) {
  double solid_volume = 0.0;
  for (double d : diameter) solid_volume += kPi / 6.0 * d * d * d;
  const double side = std::cbrt(solid_volume / cloud_phi);
  const double d_min = *std::min_element(diameter.begin(), diameter.end());
  const double d_max = *std::max_element(diameter.begin(), diameter.end());
  if (side < 2.0 * d_max) throw std::runtime_error("sample: box under twice the largest diameter; more particles");
  app::GeneratedSample out;
  out.box.lo = Vec3{{0.0, 0.0, 0.0}};
  out.box.length = Vec3{{side, side, side}};
  const int cells = std::max(1, std::min(160, static_cast<int>(side / (2.0 * d_min))));
  const double cell = side / cells;
  std::vector<std::vector<int>> grid(static_cast<std::size_t>(cells) * cells * cells);
  auto wrap = [cells](int a) { return ((a % cells) + cells) % cells; };
  auto cell_range = [&](double x, double r, int& lo, int& hi) {
    lo = static_cast<int>(std::floor((x - r) / cell));
    hi = static_cast<int>(std::floor((x + r) / cell));
    if (hi - lo + 1 > cells) {
      lo = 0;
      hi = cells - 1;
    }
  };
  std::vector<std::size_t> order(diameter.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return diameter[a] > diameter[b]; });
  std::vector<Vec3> placed(diameter.size());
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  std::uniform_real_distribution<double> uniform(0.0, side);
  const PeriodicBox& box = out.box;
  for (std::size_t n = 0; n < order.size(); ++n) {
    const std::size_t p = order[n];
    const double r = 0.5 * diameter[p];
    bool ok = false;
    Vec3 x{};
    int lo[3], hi[3];
    for (int attempt = 0; attempt < 1000000 && !ok; ++attempt) {
      x = Vec3{{uniform(rng), uniform(rng), uniform(rng)}};
      for (int d = 0; d < 3; ++d) cell_range(x[d], r, lo[d], hi[d]);
      ok = true;
      for (int i = lo[0]; i <= hi[0] && ok; ++i)
        for (int j = lo[1]; j <= hi[1] && ok; ++j)
          for (int k = lo[2]; k <= hi[2] && ok; ++k)
            for (int q : grid[(static_cast<std::size_t>(wrap(i)) * cells + wrap(j)) * cells + wrap(k)]) {
              const double contact = r + 0.5 * diameter[static_cast<std::size_t>(q)];
              if (norm2(box.minimum_image(x - placed[static_cast<std::size_t>(q)])) < contact * contact) {
                ok = false;
                break;
              }
            }
    }
    if (!ok) throw std::runtime_error("sample: could not place a sphere; lower --cloud-phi");
    placed[p] = x;
    for (int i = lo[0]; i <= hi[0]; ++i)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int k = lo[2]; k <= hi[2]; ++k)
          grid[(static_cast<std::size_t>(wrap(i)) * cells + wrap(j)) * cells + wrap(k)].push_back(static_cast<int>(p));
  }
  for (std::size_t p = 0; p < diameter.size(); ++p)
    out.particles.add_sphere(static_cast<GlobalId>(p + 1), placed[p], 0.5 * diameter[p], kDensity);
  return out;
}

//! The dense packing: log-linear diameters (app::sample_diameters), a non-touching random cloud
//! at cloud_phi, positions and box scaled affinely to phi (overlaps appear, deeper the lower
//! cloud_phi is). `library`: the cloud from app::generate_random_cloud instead (slow at large
//! ratios, see above).
app::GeneratedSample dense_packing(double ratio, long long count, double phi, double cloud_phi, std::uint64_t seed,
                                   bool library) {
  app::GeneratedSample g;
  if (library) {
    app::SampleConfig s;
    s.psd = "log-linear";
    s.size_ratio = ratio;
    s.d_max = kDMax;
    s.particles = count;
    s.seed = seed;
    s.solid_fraction = cloud_phi;
    g = app::generate_random_cloud(s, kDensity);
  } else {
    g = rsa_cloud(app::sample_diameters("log-linear", ratio, kDMax, count, seed), cloud_phi, seed);
  }
  app::compress_affinely(g, cloud_phi, phi);
  return g;
}


struct Run {
  comm::HaloMode mode = comm::HaloMode::multi;
  std::unique_ptr<app::Simulation> simulation;
  std::shared_ptr<app::ContactModule> contacts;
  std::shared_ptr<comm::GhostExchange> exchange;
  std::vector<double> step_seconds;  // per timed block
  long long rebuilds_timed = 0;
};

std::unique_ptr<Run> make_run(const app::GeneratedSample& g, const comm::Decomposition& dec, double dt, double skin,
                              comm::HaloMode mode, bool frozen) {
  auto run = std::make_unique<Run>();
  run->mode = mode;
  app::SimulationState state;
  state.box = g.box;
  state.timestep = dt;
  state.comm = MPI_COMM_WORLD;
  HostParticles mine = comm::owned_part(g.particles, g.box, dec);
  if (frozen)
    for (auto& f : mine.flags) f |= particle_flag::frozen;
  state.particles.copy_from_host(mine);
  app::ContactSettings settings;
  settings.skin = skin;
  settings.max_overlap_ratio = 1e6;  // the affinely compressed cloud starts with deep overlaps
  settings.halo = mode;
  run->contacts = std::make_shared<app::ContactModule>(
      settings, physics::make_hertz_mindlin_params(physics::ElasticMaterial{29e9, 0.2}, 0.5, 0.0, 0.5));
  run->exchange = std::make_shared<comm::GhostExchange>(dec);
  run->contacts->set_exchange(run->exchange);
  run->simulation = std::make_unique<app::Simulation>(std::move(state), IntegratorSettings{});
  run->simulation->add_module(run->contacts);
  return run;
}

//! One rank's numbers after a neighbor build, gathered on every rank.
struct RankRow {
  double owned, ghosts, stages, forward_bytes;
};

std::vector<RankRow> gather_rows(const Run& run, int ranks) {
  const comm::ExchangeStats& st = run.exchange->stats();
  RankRow mine{static_cast<double>(run.simulation->state().particles.size()), static_cast<double>(st.ghosts),
               static_cast<double>(st.stages), static_cast<double>(st.forward_bytes)};
  std::vector<RankRow> all(static_cast<std::size_t>(ranks));
  MPI_Allgather(&mine, 4, MPI_DOUBLE, all.data(), 4, MPI_DOUBLE, MPI_COMM_WORLD);
  return all;
}

struct Summary {
  double owned_mean = 0, ghosts_max = 0, ghosts_mean = 0, stages_max = 0, bytes_max = 0, bytes_mean = 0;
};

Summary summarize(const std::vector<RankRow>& rows) {
  Summary s;
  for (const RankRow& r : rows) {
    s.owned_mean += r.owned;
    s.ghosts_mean += r.ghosts;
    s.bytes_mean += r.forward_bytes;
    s.ghosts_max = std::max(s.ghosts_max, r.ghosts);
    s.stages_max = std::max(s.stages_max, r.stages);
    s.bytes_max = std::max(s.bytes_max, r.forward_bytes);
  }
  const double n = static_cast<double>(rows.size());
  s.owned_mean /= n;
  s.ghosts_mean /= n;
  s.bytes_mean /= n;
  return s;
}

const char* mode_name(comm::HaloMode m) { return m == comm::HaloMode::multi ? "multi" : "single"; }

double ratio_or_nan(double a, double b) { return b > 0 ? a / b : std::nan(""); }

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  Kokkos::initialize(argc, argv);
  int rc = 0;
  {
    int rank = 0, ranks = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    try {
      const Options o = parse(argc, argv);
      const bool per_rank = o.per_rank < 0 ? ranks <= 8 : o.per_rank != 0;
      std::vector<comm::HaloMode> modes;
      if (o.mode != "single") modes.push_back(comm::HaloMode::multi);
      if (o.mode != "multi") modes.push_back(comm::HaloMode::single);
      std::vector<bool> dynamics;  // frozen?
      if (o.dynamics != "frozen") dynamics.push_back(false);
      if (o.dynamics != "free") dynamics.push_back(true);
      const int threads = ExecSpace().concurrency();

      std::ostringstream info, ghost_table, step_table, rank_table;
      ghost_table << "| size ratio | N | box / d_max | grid | halo | owned / rank (mean) | ghosts max | ghosts mean "
                     "| ghosts / owned (mean) | messages / forward (max) | bytes / forward max | bytes / forward mean |\n"
                  << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
      step_table << "| size ratio | N | ranks x threads | dynamics | halo | step ms (median) | step ms (min-max) "
                    "| rebuilds in timed steps |\n"
                 << "|---|---|---|---|---|---|---|---|\n";
      rank_table << "| size ratio | halo | rank | owned | ghosts | messages / forward | bytes / forward |\n"
                 << "|---|---|---|---|---|---|---|\n";
      FILE* csv = nullptr;
      if (rank == 0 && !o.csv.empty()) {
        csv = std::fopen(o.csv.c_str(), "a");
        if (!csv) throw std::runtime_error("cannot open " + o.csv);
        std::fseek(csv, 0, SEEK_END);
        if (std::ftell(csv) == 0)
          std::fprintf(csv,
                       "ranks,threads,backend,particles,ratio,phi,grid,dynamics,mode,owned_mean,ghosts_max,"
                       "ghosts_mean,stages_max,fwd_bytes_max,fwd_bytes_mean,step_s_median,step_s_min,step_s_max,"
                       "rebuilds,steps,repeats\n");
      }
      if (rank == 0) {
        std::printf("# ghost_bench: %d MPI rank(s) x %d %s thread(s), phi %.2f (cloud %.2f), skin %.2f d_min, "
                    "%d x %d steps (median), %d warm-up steps\n",
                    ranks, threads, ExecSpace::name(), o.phi, o.cloud_phi, o.skin, o.repeats, o.steps, o.warmup);
        std::fflush(stdout);
      }

      for (const double ratio : o.ratios) {
        const long long n = o.particles > 0 ? o.particles : particles_for_box(o, ratio);
        const auto t_gen = std::chrono::steady_clock::now();
        const app::GeneratedSample g = dense_packing(ratio, n, o.phi, o.cloud_phi, o.seed, o.library_cloud);
        const double gen_s = seconds_since(t_gen);
        const auto& r = g.particles.radius;
        const double r_min = *std::min_element(r.begin(), r.end()), r_max = *std::max_element(r.begin(), r.end());
        const double skin = o.skin * 2.0 * r_min;
        const double dt =
            0.2 * physics::automatic_timestep(physics::ElasticMaterial{29e9, 0.2}, sphere_mass(r_min, kDensity), r_max);
        const comm::Decomposition dec(MPI_COMM_WORLD, o.grid, g.box);
        const auto& grid = dec.grid();
        char grid_s[64];
        std::snprintf(grid_s, sizeof grid_s, "%dx%dx%d", grid[0], grid[1], grid[2]);
        const double box_dmax = g.box.length[0] / (2.0 * r_max);
        // Subdomains must be thicker than the largest halo (the exchange reaches one rank only).
        const double halo = 2.0 * r_max + skin;
        for (int d = 0; d < 3; ++d)
          if (grid[d] > 1 && g.box.length[d] / grid[d] < halo) {
            std::ostringstream why;
            why << "ratio " << ratio << ", N " << n << ": subdomains " << g.box.length[d] / grid[d] / (2 * r_max)
                << " d_max thick along axis " << d << " are thinner than the largest halo " << halo / (2 * r_max)
                << " d_max: raise --particles or --box-dmax";
            throw std::invalid_argument(why.str());
          }
        if (rank == 0) {
          std::ostringstream line;
          line << "# ratio " << ratio << ": N " << n << ", box " << box_dmax << " d_max, grid " << grid_s << ", d_min "
               << 2 * r_min << " m, skin " << skin << " m, largest halo " << halo / (2 * r_max) << " d_max, dt " << dt
               << " s; sample generated in " << gen_s << " s\n";
          info << line.str();
          std::fprintf(stderr, "%s", line.str().c_str());  // progress
        }

        for (std::size_t dyn = 0; dyn < dynamics.size(); ++dyn) {
          const bool frozen = dynamics[dyn];
          const char* dyn_name = frozen ? "frozen" : "free";
          std::vector<std::unique_ptr<Run>> runs;
          for (const comm::HaloMode m : modes) runs.push_back(make_run(g, dec, dt, skin, m, frozen));
          for (auto& run : runs) run->simulation->setup();
          std::vector<std::vector<RankRow>> rows;
          for (auto& run : runs) rows.push_back(gather_rows(*run, ranks));
          for (auto& run : runs) run->simulation->run(o.warmup);
          // Timed blocks, the modes interleaved block by block.
          for (auto& run : runs) run->rebuilds_timed = -run->contacts->rebuilds();
          for (int rep = 0; rep < o.repeats; ++rep)
            for (auto& run : runs) {
              Kokkos::fence();
              MPI_Barrier(MPI_COMM_WORLD);
              const auto t0 = std::chrono::steady_clock::now();
              run->simulation->run(o.steps);
              Kokkos::fence();
              MPI_Barrier(MPI_COMM_WORLD);
              double t = seconds_since(t0) / o.steps;
              MPI_Allreduce(MPI_IN_PLACE, &t, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
              run->step_seconds.push_back(t);
            }
          for (auto& run : runs) run->rebuilds_timed += run->contacts->rebuilds();
          if (rank != 0) continue;

          std::vector<Summary> sums;
          for (std::size_t k = 0; k < runs.size(); ++k) sums.push_back(summarize(rows[k]));
          char line[512];
          if (dyn == 0) {  // the ghosts after the first build: the same for both dynamics
            for (std::size_t k = 0; k < runs.size(); ++k) {
              const Summary& s = sums[k];
              std::snprintf(line, sizeof line,
                            "| %g | %lld | %.1f | %s | %s | %.0f | %.0f | %.0f | %.3f | %.0f | %.0f | %.0f |\n", ratio,
                            n, box_dmax, grid_s, mode_name(runs[k]->mode), s.owned_mean, s.ghosts_max, s.ghosts_mean,
                            ratio_or_nan(s.ghosts_mean, s.owned_mean), s.stages_max, s.bytes_max, s.bytes_mean);
              ghost_table << line;
              for (int q = 0; q < ranks && per_rank; ++q) {
                const RankRow& rr = rows[k][static_cast<std::size_t>(q)];
                std::snprintf(line, sizeof line, "| %g | %s | %d | %.0f | %.0f | %.0f | %.0f |\n", ratio,
                              mode_name(runs[k]->mode), q, rr.owned, rr.ghosts, rr.stages, rr.forward_bytes);
                rank_table << line;
              }
            }
            if (runs.size() == 2) {
              const Summary &m = sums[0], &s = sums[1];
              std::snprintf(line, sizeof line,
                            "| %g | | | | **single / multi** | | %.2f | %.2f | | %.2f | %.2f | %.2f |\n", ratio,
                            ratio_or_nan(s.ghosts_max, m.ghosts_max), ratio_or_nan(s.ghosts_mean, m.ghosts_mean),
                            ratio_or_nan(s.stages_max, m.stages_max), ratio_or_nan(s.bytes_max, m.bytes_max),
                            ratio_or_nan(s.bytes_mean, m.bytes_mean));
              ghost_table << line;
            }
          }
          for (std::size_t k = 0; k < runs.size(); ++k) {
            const Run& run = *runs[k];
            const Summary& s = sums[k];
            const auto& ts = run.step_seconds;
            const double med = median(ts), lo = *std::min_element(ts.begin(), ts.end()),
                         hi = *std::max_element(ts.begin(), ts.end());
            std::snprintf(line, sizeof line, "| %g | %lld | %d x %d | %s | %s | %.2f | %.2f-%.2f | %lld |\n", ratio, n,
                          ranks, threads, dyn_name, mode_name(run.mode), 1e3 * med, 1e3 * lo, 1e3 * hi,
                          run.rebuilds_timed);
            step_table << line;
            if (csv)
              std::fprintf(csv,
                           "%d,%d,%s,%lld,%g,%g,%s,%s,%s,%.1f,%.0f,%.1f,%.0f,%.0f,%.1f,%.6e,%.6e,%.6e,%lld,%d,%d\n",
                           ranks, threads, ExecSpace::name(), n, ratio, o.phi, grid_s, dyn_name, mode_name(run.mode),
                           s.owned_mean, s.ghosts_max, s.ghosts_mean, s.stages_max, s.bytes_max, s.bytes_mean, med, lo,
                           hi, run.rebuilds_timed, o.steps, o.repeats);
          }
          if (runs.size() == 2) {
            std::vector<double> per_block;  // single / multi, block by block (side by side)
            for (int rep = 0; rep < o.repeats; ++rep)
              per_block.push_back(runs[1]->step_seconds[static_cast<std::size_t>(rep)] /
                                  runs[0]->step_seconds[static_cast<std::size_t>(rep)]);
            std::snprintf(line, sizeof line, "| %g | | | %s | **single / multi** | %.3f | %.3f-%.3f | |\n", ratio,
                          dyn_name, median(per_block), *std::min_element(per_block.begin(), per_block.end()),
                          *std::max_element(per_block.begin(), per_block.end()));
            step_table << line;
          }
          if (csv) std::fflush(csv);
        }
      }
      if (rank == 0) {
        std::printf("\n%s\n%s", info.str().c_str(), ghost_table.str().c_str());
        if (per_rank) std::printf("\n%s", rank_table.str().c_str());
        std::printf("\n%s", step_table.str().c_str());
        std::printf(
            "\n# ghosts: after the first neighbor build. messages / bytes: what one forward communication (ghost "
            "position, velocity, spin: 72 B per ghost) sends from a rank. step: the slowest rank's time per step, "
            "per block; its single / multi row is the median (min-max) of the per-block ratios.\n");
      }
      if (csv) std::fclose(csv);
    } catch (const std::exception& e) {
      if (rank == 0) std::fprintf(stderr, "ghost_bench: %s\n", e.what());
      rc = 1;
    }
  }
  Kokkos::finalize();
  MPI_Finalize();
  return rc;
}
