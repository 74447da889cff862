// Neighbor-search benchmark (issue 4): build time, candidate pairs, stored pairs and memory of
// "bin" and "multi" (1 to 4 levels, and the automatic choice) on dense random packings of both
// PSD families over a range of size ratios. Not a test: run by hand or by run_neighbor_bench.sh.
//
//   neighbor_bench [--n N] [--ratios 1.2,2,...] [--psd log,linear] [--methods bin,multi1,...,auto]
//                  [--repeats R] [--phi PHI] [--skin F] [--max-seconds S] [--csv FILE]
//                  [--write-data DIR] [--read-data DIR] [--data-only]
//
// Configuration: a random non-overlapping cloud at solid fraction 0.3 (app::generate_random_cloud)
// compressed affinely to --phi (default 0.6; overlaps are fine for a timing). When a box side would
// fall under twice the largest cut-off (few particles at high size ratio), the compression stops
// there and the table says so in the phi column. --read-data DIR reads the packings that an earlier
// --write-data DIR wrote (same --n, ratios and psd; the files keep every digit), which skips the
// generation (two minutes at ratio 100).
// Methods: bin, multiN (N levels), auto (automatic level count); a suffix sK (multi2s1, auto s2,
// multi1s2) fixes the subdivision (LevelSpec::subdivision: 1 = full-size cells, 2 = sub-cells
// wherever the grid allows; default automatic). atF1/F2/...: explicit level boundaries
// (LevelSpec::upper_diameters) at diameters F1 d_max, F2 d_max, ... A final w (multi3w) walks
// every cross-level stencil (LevelSpec::cross_level_lists off).
// Threads: OMP_NUM_THREADS. The table's "cpu (s)" column is the process CPU time per build (median):
// with one thread on a loaded machine it measures the work better than the wall time "build (s)".
#include <Kokkos_Core.hpp>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "io/lammps_data.hpp"
#include "protocol/sample.hpp"
#include "neighbor/multi_level_search.hpp"
#include "neighbor/neighbor_search.hpp"

namespace {

using namespace polydem;

struct Options {
  long long n = 100000;
  std::vector<double> ratios{1.2, 2, 5, 10, 20, 50, 100};
  std::vector<std::string> psds{"log", "linear"};
  std::vector<std::string> methods{"bin", "multi1", "multi2", "multi3", "multi4", "auto"};
  int repeats = 5;
  double phi = 0.6;
  double skin_fraction = 0.1;
  double max_seconds = 20.0;  // stop repeating a method once its builds took this long in total
  std::string csv, data_dir, read_dir;
  bool data_only = false;
};

std::vector<std::string> split_on(const std::string& s, char separator) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, separator);)
    if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<std::string> split(const std::string& s) { return split_on(s, ','); }

Options parse(int argc, char** argv) {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string key = argv[a];
    auto value = [&]() -> std::string {
      if (a + 1 >= argc) throw std::runtime_error("missing value after " + key);
      return argv[++a];
    };
    if (key == "--n") o.n = std::stoll(value());
    else if (key == "--ratios") {
      o.ratios.clear();
      for (const auto& r : split(value())) o.ratios.push_back(std::stod(r));
    } else if (key == "--psd") o.psds = split(value());
    else if (key == "--methods") o.methods = split(value());
    else if (key == "--repeats") o.repeats = std::stoi(value());
    else if (key == "--phi") o.phi = std::stod(value());
    else if (key == "--skin") o.skin_fraction = std::stod(value());
    else if (key == "--max-seconds") o.max_seconds = std::stod(value());
    else if (key == "--csv") o.csv = value();
    else if (key == "--write-data") o.data_dir = value();
    else if (key == "--read-data") o.read_dir = value();
    else if (key == "--data-only") o.data_only = true;
    else throw std::runtime_error("unknown option " + key + " (see the comment at the top of neighbor_bench.cpp)");
  }
  return o;
}

struct Packing {
  PeriodicBox box;
  HostParticles particles;
  double phi = 0.0;
  double d_min = 0.0;
};

std::string data_name(const std::string& dir, const std::string& psd, double ratio, long long n) {
  char name[256];
  std::snprintf(name, sizeof name, "%s/%s_ratio%g_n%lld.data", dir.c_str(), psd.c_str(), ratio, n);
  return name;
}

//! A packing written by --write-data (d_max = 1 mm, as make_packing).
Packing read_packing(const std::string& path, double ratio) {
  app::LammpsData data = app::read_lammps_data(path);
  Packing p;
  p.box = data.box;
  p.particles = data.particles;
  p.d_min = 1e-3 / ratio;
  double solid = 0.0;
  for (double r : p.particles.radius) solid += 4.0 / 3.0 * 3.14159265358979323846 * r * r * r;
  p.phi = solid / p.box.volume();
  return p;
}

Packing make_packing(const std::string& psd, double ratio, long long n, double phi, double skin_fraction) {
  app::SampleConfig s;
  s.psd = ratio == 1.0 ? "mono" : (psd == "log" ? "log-linear" : "linear");
  s.size_ratio = ratio;
  s.d_max = 1e-3;
  s.particles = n;
  s.seed = 12345;
  s.solid_fraction = 0.3;
  app::GeneratedSample cloud = app::generate_random_cloud(s, 2650.0);
  double solid = 0.0, r_max = 0.0, r_min = 1e300;
  for (double r : cloud.particles.radius) {
    solid += 4.0 / 3.0 * 3.14159265358979323846 * r * r * r;
    r_max = std::max(r_max, r);
    r_min = std::min(r_min, r);
  }
  Packing p;
  p.d_min = s.d_max / ratio;
  const double skin = skin_fraction * p.d_min;
  // Affine compression towards the target fraction, no further than the box limit of the search.
  const double side = cloud.box.length[0];
  const double wanted = std::cbrt(solid / phi);
  const double limit = 2.0 * (2.0 * r_max + skin) * 1.0001;
  const double new_side = std::max(wanted, limit);
  const double scale = new_side / side;
  p.box = cloud.box;
  for (int d = 0; d < 3; ++d) p.box.length[d] = new_side;
  p.particles = cloud.particles;
  for (auto& x : p.particles.position)
    for (int d = 0; d < 3; ++d) x[d] = p.box.lo[d] + (x[d] - cloud.box.lo[d]) * scale;
  p.phi = solid / p.box.volume();
  return p;
}

struct Row {
  std::string method;
  int levels;
  std::string psd;
  double ratio;
  long long n;
  double seconds;
  double cpu_seconds;  //!< CPU time of the process (all threads) per build, median
  long long candidates, pairs;
  std::size_t memory;
  double phi;
  long long cells;  //!< stencil cells scanned (table only)
  long long rows;   //!< stencil rows scanned (table only)
};

//! CPU time of the whole process: on a loaded machine, with one thread, a better measure of the
//! work than wall time (it leaves out the time spent waiting for a core).
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

Row run(const std::string& method, const Packing& pack, const Particles& particles, const std::string& psd,
        double ratio, const Options& o) {
  neighbor::LevelSpec spec;
  std::string kind = "multi";
  std::string name = method;
  if (name.size() > 1 && name.back() == 'w') {  // ...w: walk every cross-level stencil (no lists)
    spec.cross_level_lists = false;
    name.pop_back();
  }
  const std::size_t s_at = name.find('s', 1);
  std::string base = name;
  if (name.rfind("at", 0) == 0) {
    // at0.2/0.5: explicit level boundaries, as diameters in units of d_max (1 mm)
    for (const auto& f : split_on(name.substr(2), '/')) spec.upper_diameters.push_back(std::stod(f) * 1e-3);
    base = "at";
  } else if (name != "bin" && s_at != std::string::npos) {
    spec.subdivision = std::stoi(name.substr(s_at + 1));
    base = name.substr(0, s_at);
  }
  if (base == "bin") kind = "bin";
  else if (base == "auto" || base == "at") spec.count = 0;
  else if (base.rfind("multi", 0) == 0) spec.count = std::stoi(base.substr(5));
  else throw std::runtime_error("unknown method " + method);
  auto search = neighbor::make_neighbor_search(kind, spec);
  const double skin = o.skin_fraction * pack.d_min;
  neighbor::NeighborList list;
  // Built as the run loop would: particles in locality order first (this untimed build also makes
  // the automatic choice, which times candidates itself).
  Particles sorted = particles;  // shares the Views; permute() gives `sorted` new ones
  permute(sorted, search->locality_order(particles, pack.box, skin));
  search->build(sorted, pack.box, skin, list);
  std::vector<double> times, cpu_times;
  double total = 0.0;
  for (int r = 0; r < o.repeats && (r == 0 || total < o.max_seconds); ++r) {
    const double cpu0 = process_cpu_seconds();
    search->build(sorted, pack.box, skin, list);
    cpu_times.push_back(process_cpu_seconds() - cpu0);
    times.push_back(search->stats().build_seconds);
    total += times.back();
  }
  {
    // Fingerprint of the list (offsets and partners, in order): two versions of the code that
    // store the same list print the same hash.
    const auto offsets = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.offsets);
    const auto partners = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.neighbors);
    unsigned long long hash = 1469598103934665603ULL;
    auto mix = [&hash](long long v) { hash = (hash ^ static_cast<unsigned long long>(v)) * 1099511628211ULL; };
    for (std::size_t i = 0; i < offsets.extent(0); ++i) mix(offsets(i));
    for (std::size_t i = 0; i < partners.extent(0); ++i) mix(partners(i));
    std::fprintf(stderr, "# list %s ratio %g: hash %016llx\n", method.c_str(), ratio, hash);
  }
  if (base == "auto" || std::getenv("NB_LEVELS")) {
    std::ostringstream levels;
    search->print_levels(levels);
    std::cout << levels.str();
  }
  const auto& s = search->stats();
  return Row{base == "auto" ? "multi-auto" + method.substr(base.size()) : method, s.levels, psd, ratio, static_cast<long long>(particles.size()),
             median(times), median(cpu_times), s.candidates, s.pairs, s.memory_bytes, pack.phi, s.cells, s.rows};
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  Kokkos::initialize(argc, argv);
  int status = 0;
  try {
    const Options o = parse(argc, argv);
    std::ofstream csv;
    if (!o.csv.empty()) {
      csv.open(o.csv);
      if (!csv) throw std::runtime_error("cannot write " + o.csv);
      csv << "method,levels,psd,size_ratio,n,build_seconds,candidates,pairs,memory_bytes\n";
    }
    std::printf("%-12s %6s %-6s %6s %8s %6s %12s %12s %14s %11s %11s %12s %12s %9s\n", "method", "levels", "psd",
                "ratio", "n", "phi", "build (s)", "cpu (s)", "candidates", "cells", "rows", "pairs", "memory (MB)",
                "us/part");
    for (const auto& psd : o.psds) {
      for (double ratio : o.ratios) {
        const auto t0 = std::chrono::steady_clock::now();
        const Packing pack = o.read_dir.empty() ? make_packing(psd, ratio, o.n, o.phi, o.skin_fraction)
                                                : read_packing(data_name(o.read_dir, psd, ratio, o.n), ratio);
        std::fprintf(stderr, "# %s ratio %g: %zu particles, phi %.3f, box %.4g m, generated in %.1f s\n",
                     psd.c_str(), ratio, pack.particles.size(), pack.phi, pack.box.length[0],
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (!o.data_dir.empty()) {
          const std::string name = data_name(o.data_dir, psd, ratio, o.n);
          app::write_lammps_data(name, pack.box, pack.particles, "neighbor_bench packing");
          std::printf("# data %s d_min %.9g skin %.9g phi %.4f\n", name.c_str(), pack.d_min, o.skin_fraction * pack.d_min,
                      pack.phi);
        }
        if (o.data_only) continue;
        Particles particles;
        particles.copy_from_host(pack.particles);
        for (const auto& method : o.methods) {
          const Row r = run(method, pack, particles, psd, ratio, o);
          std::printf("%-12s %6d %-6s %6g %8lld %6.3f %12.5f %12.5f %14lld %11lld %11lld %12lld %12.2f %9.3f\n",
                      r.method.c_str(), r.levels, r.psd.c_str(), r.ratio, r.n, r.phi, r.seconds, r.cpu_seconds,
                      r.candidates, r.cells, r.rows, r.pairs,
                      r.memory / 1e6, 1e6 * r.seconds / r.n);
          std::fflush(stdout);
          if (csv) {
            csv << r.method << ',' << r.levels << ',' << r.psd << ',' << r.ratio << ',' << r.n << ',' << r.seconds
                << ',' << r.candidates << ',' << r.pairs << ',' << r.memory << '\n';
            csv.flush();
          }
        }
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "neighbor_bench: " << e.what() << "\n";
    status = 1;
  }
  Kokkos::finalize();
  MPI_Finalize();
  return status;
}
