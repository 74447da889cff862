// Force-kernel benchmark (issue 3): Hertz–Mindlin with history over a half neighbor list on a
// dense random packing; particle-steps per second of the contact force pass alone, beside a
// memory-bound estimate from the bytes each slot moves and the machine's measured bandwidth.
//
//   build/perf/force_bench [--n 100000,1000000] [--ratios 1,10] [--reps 20] [--phi 0.5]
//                          [--updates time_consistent,lammps2021]
//   build/perf/force_bench --dump FILE [--n 20000] [--ratios 10] [--phi 0.5] [--config DUMP]
//
// --updates: the tangential updates to time (physics/hertz_mindlin.hpp), one row each; with more
// than one, their passes alternate rep by rep on the same packing and list, so that the ratio
// is measured side by side under the same machine load.
//
// The packing is a random non-touching cloud compressed affinely to --phi (overlaps are not
// physical, but the pair set and the kernel's memory traffic are those of a dense packing).
//
// --dump (issue 9, the CPU/GPU check of perf/gpu_check.sh): one such packing (the first --n and
// --ratios, default 20000 and 10), with random angular velocities and a box strain rate too, so
// that every term of the contact law is exercised; the multi-level list is built (locality sort
// first, as a run does) and two force passes with history advance run at the automatic time step
// (the second reads the history the first wrote). FILE gets, as text with 17 significant digits,
// the state and the force and torque of every particle by global id, then the list's pair set by
// global ids (smaller id first, sorted). perf/compare_dump.py compares two such files.
// --config DUMP starts from the state written in an earlier dump instead (box, ids, positions,
// radii, velocities, spins; ratio and phi from its header), so that a second backend computes
// bit for bit the same problem whatever its host compiler made of the sample generation.
#include <Kokkos_Core.hpp>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "protocol/sample.hpp"
#include "neighbor/neighbor_search.hpp"
#include "physics/material.hpp"
#include "physics/contact_forces.hpp"
#include "bench_options.hpp"

using namespace polydem;

namespace {

using bench::parse_list;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

//! STREAM triad a = b + s c on n doubles: bytes per second (3 arrays of 8 bytes per element).
double triad_bandwidth(int n) {
  Kokkos::View<double*, MemSpace> a("a", n), b("b", n), c("c", n);
  Kokkos::deep_copy(b, 1.0);
  Kokkos::deep_copy(c, 2.0);
  std::vector<double> times;
  for (int rep = 0; rep < 10; ++rep) {
    Kokkos::fence();
    const auto t0 = std::chrono::steady_clock::now();
    Kokkos::parallel_for(
        "triad", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(const int i) { a(i) = b(i) + 3.0 * c(i); });
    Kokkos::fence();
    times.push_back(seconds_since(t0));
  }
  std::sort(times.begin(), times.end());
  return 24.0 * n / times[times.size() / 2];
}

//! The benchmark's packing: a seeded random non-touching cloud (log-linear PSD, or mono at ratio
//! 1; d_max = 1 mm, solid fraction 0.15) compressed affinely to `phi`, with small random velocities.
//! The benchmark's list: particles sorted for locality, then the multi-level list at `skin`
//! (`levels`: the size levels it chose).
neighbor::NeighborList sorted_list(Particles& particles, const PeriodicBox& box, double skin, int* levels = nullptr) {
  auto search = neighbor::make_neighbor_search("multi", 0);
  const auto order = search->locality_order(particles, box, skin);
  permute(particles, order);
  neighbor::NeighborList list;
  search->build(particles, box, skin, list);
  if (levels) *levels = search->stats().levels;
  return list;
}

const physics::ElasticMaterial bench_material{29e9, 0.2};  //!< the paper's glass beads

//! Hertz–Mindlin forces of the paper's material (e 0.5, μ 0.3, no tangential damping) over `list`.
physics::ContactForces bench_forces(const neighbor::NeighborList& list,
                                    physics::TangentialUpdate update = physics::TangentialUpdate::time_consistent) {
  physics::ContactForces forces(physics::make_hertz_mindlin_params(bench_material, 0.5, 0.0, 0.3, update));
  forces.adopt_list(list, Kokkos::View<int*, MemSpace>());
  return forces;
}

app::GeneratedSample dense_cloud(double n, double ratio, double phi) {
  app::SampleConfig s;
  s.psd = ratio > 1.0 ? "log-linear" : "mono";
  s.size_ratio = ratio;
  s.d_max = 1e-3;
  s.particles = static_cast<std::int64_t>(n);
  s.seed = 1;
  s.solid_fraction = 0.15;
  app::GeneratedSample g = app::generate_random_cloud(s, 2650.0);
  app::compress_affinely(g, s.solid_fraction, phi);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (auto& v : g.particles.velocity) v = Vec3{{1e-3 * n01(rng), 1e-3 * n01(rng), 1e-3 * n01(rng)}};
  return g;
}

//! The state a dump starts from, read back from a dump (--config): box, ids, positions, radii,
//! velocities, spins (mass and inertia follow from radius and the density, as generated). Throws
//! std::runtime_error on a malformed file.
app::GeneratedSample read_dump_state(const std::string& path, double& ratio, double& phi) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (!f) throw std::runtime_error("force_bench: cannot read " + path);
  app::GeneratedSample g;
  char line[4096];
  bool in_particles = false, have_box = false;
  while (std::fgets(line, sizeof line, f)) {
    const std::string text = line;
    if (text.rfind("# n ", 0) == 0) {
      std::istringstream in(text.substr(2));
      std::string key;
      double value;
      while (in >> key >> value) {
        if (key == "ratio") ratio = value;
        else if (key == "phi") phi = value;
      }
    } else if (text.rfind("# box ", 0) == 0) {
      std::istringstream in(text.substr(6));
      PeriodicBox& b = g.box;
      have_box = static_cast<bool>(in >> b.lo[0] >> b.lo[1] >> b.lo[2] >> b.length[0] >> b.length[1] >> b.length[2] >>
                                   b.strain_rate[0] >> b.strain_rate[1] >> b.strain_rate[2]);
    } else if (text.rfind("# particles", 0) == 0) {
      in_particles = true;
    } else if (text.rfind("# pairs", 0) == 0) {
      break;
    } else if (in_particles && text[0] != '#') {
      std::istringstream in(text);
      long long id;
      Vec3 x, v, w;
      double r;
      if (!(in >> id >> x[0] >> x[1] >> x[2] >> r >> v[0] >> v[1] >> v[2] >> w[0] >> w[1] >> w[2]))
        throw std::runtime_error("force_bench: " + path + ": bad particle line: " + text);
      g.particles.add_sphere(static_cast<GlobalId>(id), x, r, 2650.0);
      g.particles.velocity.back() = v;
      g.particles.angular_velocity.back() = w;
    }
  }
  std::fclose(f);
  if (!have_box || g.particles.size() == 0) throw std::runtime_error("force_bench: " + path + ": no box or no particles");
  return g;
}

//! --dump: see the header. Returns the exit status.
int dump_forces(const std::string& path, const std::string& config, double n, double ratio, double phi) {
  app::GeneratedSample g;
  if (!config.empty()) {
    g = read_dump_state(config, ratio, phi);
  } else {
    g = dense_cloud(n, ratio, phi);
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n01(0.0, 1.0);
    for (std::size_t i = 0; i < g.particles.size(); ++i) {
      const double w = 1e-3 / g.particles.radius[i];  // surface speed ~ the translational speeds
      g.particles.angular_velocity[i] = Vec3{{w * n01(rng), w * n01(rng), w * n01(rng)}};
    }
    g.box.strain_rate = Vec3{{0.5, 0.5, -1.0}};  // affine velocity ~1e-3 m/s across a contact
  }

  Particles particles;
  particles.copy_from_host(g.particles);
  const double skin = 0.1e-3 / ratio;
  int levels = 0;
  const neighbor::NeighborList list = sorted_list(particles, g.box, skin, &levels);
  physics::ContactForces forces = bench_forces(list);
  double m_min = 1e300, r_max = 0.0;
  for (std::size_t i = 0; i < g.particles.size(); ++i) {
    m_min = std::min(m_min, g.particles.mass[i]);
    r_max = std::max(r_max, g.particles.radius[i]);
  }
  const double dt = physics::automatic_timestep(bench_material, m_min, r_max);
  for (int pass = 0; pass < 2; ++pass) {
    particles.zero_forces();
    forces.compute(particles, g.box, dt, true);
  }
  Kokkos::fence();
  const physics::ContactCheck check = forces.check(particles, g.box);
  const HostParticles h = particles.copy_to_host();

  const auto offsets = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.offsets);
  const auto neighbors = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.neighbors);
  std::vector<std::pair<GlobalId, GlobalId>> pairs;
  pairs.reserve(static_cast<std::size_t>(list.pairs()));
  for (int i = 0; i < list.count; ++i)
    for (int k = offsets(i); k < offsets(i + 1); ++k) {
      const GlobalId a = h.id[i], b = h.id[neighbors(k)];
      pairs.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(pairs.begin(), pairs.end());
  std::vector<std::size_t> by_id(h.size());
  for (std::size_t i = 0; i < by_id.size(); ++i) by_id[i] = i;
  std::sort(by_id.begin(), by_id.end(), [&](std::size_t a, std::size_t b) { return h.id[a] < h.id[b]; });

  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "force_bench: cannot write %s\n", path.c_str());
    return 1;
  }
  std::fprintf(f, "# polydem force dump 1\n# backend %s concurrency %d\n", ExecSpace::name(), ExecSpace().concurrency());
  std::fprintf(f, "# n %zu ratio %.17g phi %.17g skin %.17g dt %.17g levels %d\n", h.size(), ratio, phi, skin, dt,
               levels);
  std::fprintf(f, "# box %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", g.box.lo[0], g.box.lo[1],
               g.box.lo[2], g.box.length[0], g.box.length[1], g.box.length[2], g.box.strain_rate[0],
               g.box.strain_rate[1], g.box.strain_rate[2]);
  std::fprintf(f, "# contacts %d pairs %zu max_overlap_ratio %.17g\n", check.contacts, pairs.size(),
               check.max_overlap_ratio);
  std::fprintf(f, "# particles %zu: id x y z radius vx vy vz wx wy wz fx fy fz tx ty tz\n", h.size());
  for (std::size_t i : by_id) {
    std::fprintf(f, "%lld", static_cast<long long>(h.id[i]));
    const Vec3* vectors[] = {&h.position[i], nullptr, &h.velocity[i], &h.angular_velocity[i], &h.force[i], &h.torque[i]};
    for (const Vec3* v : vectors) {
      if (!v) {
        std::fprintf(f, " %.17g", h.radius[i]);
        continue;
      }
      for (int d = 0; d < 3; ++d) std::fprintf(f, " %.17g", (*v)[d]);
    }
    std::fputc('\n', f);
  }
  std::fprintf(f, "# pairs %zu: id_a id_b\n", pairs.size());
  for (const auto& p : pairs) std::fprintf(f, "%lld %lld\n", static_cast<long long>(p.first), static_cast<long long>(p.second));
  const bool ok = std::fclose(f) == 0;
  std::printf("force_bench --dump %s: %s, %d threads, n = %zu, ratio %g, %d levels, %zu pairs, %d contacts, dt = %.6e s%s%s\n",
              path.c_str(), ExecSpace::name(), ExecSpace().concurrency(), h.size(), ratio, levels,
              pairs.size(), check.contacts, dt, config.empty() ? "" : "; state read from ", config.c_str());
  return ok ? 0 : 1;
}

}  // namespace

//! CPU seconds of the whole process (all threads): on a shared machine, with one thread, a
//! steadier measure of a kernel's cost than wall time (time spent descheduled is not counted).
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  Kokkos::initialize(argc, argv);
  {
    std::vector<double> sizes{1e5, 1e6}, ratios{1.0, 10.0};
    int reps = 20;
    double phi = 0.5;
    std::string dump, config;
    std::vector<std::string> update_names{"time_consistent"};
    bool sizes_given = false, ratios_given = false;
    for (int a = 1; a + 1 < argc; a += 2) {
      const std::string key = argv[a], value = argv[a + 1];
      if (key == "--n") sizes = parse_list(value), sizes_given = true;
      else if (key == "--ratios") ratios = parse_list(value), ratios_given = true;
      else if (key == "--reps") reps = std::stoi(value);
      else if (key == "--phi") phi = std::stod(value);
      else if (key == "--dump") dump = value;
      else if (key == "--config") config = value;
      else if (key == "--updates") {
        update_names.clear();
        std::stringstream list(value);
        for (std::string name; std::getline(list, name, ',');) update_names.push_back(name);
      }
    }
    std::vector<physics::TangentialUpdate> updates;
    for (const auto& name : update_names) {
      if (name != "time_consistent" && name != "lammps2021") {
        std::fprintf(stderr, "force_bench: --updates: '%s' is not time_consistent or lammps2021\n", name.c_str());
        return 2;
      }
      updates.push_back(name == "lammps2021" ? physics::TangentialUpdate::lammps2021
                                             : physics::TangentialUpdate::time_consistent);
    }
    if (!dump.empty()) {
      int status = 1;
      try {
        status = dump_forces(dump, config, sizes_given ? sizes.at(0) : 20000.0, ratios_given ? ratios.at(0) : 10.0, phi);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s\n", e.what());
      }
      Kokkos::finalize();
      MPI_Finalize();
      return status;
    }
    const double bandwidth = triad_bandwidth(20'000'000);
    std::printf("# force_bench: %s, %d threads; STREAM-triad bandwidth %.2f GB/s\n", ExecSpace::name(),
                ExecSpace().concurrency(), bandwidth * 1e-9);
    std::printf("%9s %6s %16s %9s %10s %12s %14s %14s %10s %14s\n", "n", "ratio", "update", "pairs/p", "contacts/p",
                "seconds/step", "particle-st/s", "bound p-st/s", "fraction", "cpu-s/step");
    for (double n : sizes)
      for (double ratio : ratios) {
        app::GeneratedSample g = dense_cloud(n, ratio, phi);

        Particles particles;
        particles.copy_from_host(g.particles);
        const double skin = 0.1e-3 / ratio;
        const neighbor::NeighborList list = sorted_list(particles, g.box, skin);
        std::vector<physics::ContactForces> forces;
        for (const auto update : updates) forces.push_back(bench_forces(list, update));
        const physics::ContactCheck check = forces.front().check(particles, g.box);

        const std::size_t k = forces.size();
        std::vector<std::vector<double>> times(k), cpu_times(k);
        for (int rep = 0; rep < reps + 2; ++rep)
          for (std::size_t u = 0; u < k; ++u) {  // alternated: the same load for every update
            particles.zero_forces();
            Kokkos::fence();
            const auto t0 = std::chrono::steady_clock::now();
            const double c0 = process_cpu_seconds();
            forces[u].compute(particles, g.box, 1e-9, true);
            Kokkos::fence();
            if (rep >= 2) {  // two warm-up passes
              times[u].push_back(seconds_since(t0));
              cpu_times[u].push_back(process_cpu_seconds() - c0);
            }
          }
        for (std::size_t u = 0; u < k; ++u) {
          std::sort(times[u].begin(), times[u].end());
          std::sort(cpu_times[u].begin(), cpu_times[u].end());
          const double t = times[u][times[u].size() / 2];
          const double cpu = cpu_times[u][cpu_times[u].size() / 2];
          // Bytes per slot moved by the two kernels: neighbor index 4, partner's position, velocity,
          // angular velocity 72, radius and mass 16, history read + write 48, slot force and partner
          // torque written 48, then in the gather the reverse index 4 and the two slot vectors 48.
          // Per particle: its own state 104 read, force and torque read-modified-written twice 96,
          // offsets 8. Partner data is counted as if it always came from memory: an upper bound on
          // the traffic, so the bound below is optimistic for a well-sorted list.
          const double pairs = list.pairs();
          const double bytes = pairs * (4 + 72 + 16 + 48 + 48 + 4 + 48) + n * (104 + 96 + 8);
          const double bound = n / (bytes / bandwidth);
          std::printf("%9.0f %6.1f %16s %9.2f %10.2f %12.4e %14.4e %14.4e %10.2f %14.4e\n", n, ratio,
                      update_names[u].c_str(), pairs / n, 2.0 * check.contacts / n, t, n / t, bound,
                      (n / t) / bound, cpu);
        }
        for (std::size_t u = 1; u < k; ++u)  // medians of the alternated passes
          std::printf("# n %.0f ratio %.1f: %s / %s seconds per pass = %.3f\n", n, ratio, update_names[u].c_str(),
                      update_names[0].c_str(), times[u][times[u].size() / 2] / times[0][times[0].size() / 2]);
      }
  }
  Kokkos::finalize();
  MPI_Finalize();
  return 0;
}
