// Force-kernel benchmark (issue 3): Hertz–Mindlin with history over a half neighbor list on a
// dense random packing; particle-steps per second of the contact force pass alone, beside a
// memory-bound estimate from the bytes each slot moves and the machine's measured bandwidth.
//
//   build/perf/force_bench [--n 100000,1000000] [--ratios 1,10] [--reps 20] [--phi 0.5]
//
// The packing is a random non-touching cloud compressed affinely to --phi (overlaps are not
// physical, but the pair set and the kernel's memory traffic are those of a dense packing).
#include <Kokkos_Core.hpp>
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "app/sample.hpp"
#include "neighbor/neighbor_search.hpp"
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

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  Kokkos::initialize(argc, argv);
  {
    std::vector<double> sizes{1e5, 1e6}, ratios{1.0, 10.0};
    int reps = 20;
    double phi = 0.5;
    for (int a = 1; a + 1 < argc; a += 2) {
      const std::string key = argv[a], value = argv[a + 1];
      if (key == "--n") sizes = parse_list(value);
      else if (key == "--ratios") ratios = parse_list(value);
      else if (key == "--reps") reps = std::stoi(value);
      else if (key == "--phi") phi = std::stod(value);
    }
    const double bandwidth = triad_bandwidth(20'000'000);
    std::printf("# force_bench: %s, %d threads; STREAM-triad bandwidth %.2f GB/s\n", ExecSpace::name(),
                ExecSpace::concurrency(), bandwidth * 1e-9);
    std::printf("%9s %6s %9s %10s %12s %14s %14s %10s\n", "n", "ratio", "pairs/p", "contacts/p",
                "seconds/step", "particle-st/s", "bound p-st/s", "fraction");
    for (double n : sizes)
      for (double ratio : ratios) {
        app::SampleConfig s;
        s.psd = ratio > 1.0 ? "log-linear" : "mono";
        s.size_ratio = ratio;
        s.d_max = 1e-3;
        s.particles = static_cast<std::int64_t>(n);
        s.seed = 1;
        s.solid_fraction = 0.15;
        app::GeneratedSample g = app::generate_random_cloud(s, 2650.0);
        const double scale = std::cbrt(s.solid_fraction / phi);
        for (auto& x : g.particles.position)
          for (int d = 0; d < 3; ++d) x[d] *= scale;
        for (int d = 0; d < 3; ++d) g.box.length[d] *= scale;
        std::mt19937_64 rng(3);
        std::normal_distribution<double> n01(0.0, 1.0);
        for (auto& v : g.particles.velocity) v = Vec3{{1e-3 * n01(rng), 1e-3 * n01(rng), 1e-3 * n01(rng)}};

        Particles particles;
        particles.copy_from_host(g.particles);
        const double skin = 0.1e-3 / ratio;
        auto search = neighbor::make_neighbor_search("multi", 0);
        const auto order = search->locality_order(particles, g.box, skin);
        permute(particles, order);
        neighbor::NeighborList list;
        search->build(particles, g.box, skin, list);
        physics::ContactForces forces(physics::make_hertz_mindlin_params(physics::ElasticMaterial{29e9, 0.2}, 0.5,
                                                                         0.0, 0.3));
        forces.adopt_list(list, Kokkos::View<int*, MemSpace>());
        const physics::ContactCheck check = forces.check(particles, g.box);

        std::vector<double> times;
        for (int rep = 0; rep < reps + 2; ++rep) {
          particles.zero_forces();
          Kokkos::fence();
          const auto t0 = std::chrono::steady_clock::now();
          forces.compute(particles, g.box, 1e-9, true);
          Kokkos::fence();
          if (rep >= 2) times.push_back(seconds_since(t0));  // two warm-up passes
        }
        std::sort(times.begin(), times.end());
        const double t = times[times.size() / 2];
        // Bytes per slot moved by the two kernels: neighbor index 4, partner's position, velocity,
        // angular velocity 72, radius and mass 16, history read + write 48, slot force and partner
        // torque written 48, then in the gather the reverse index 4 and the two slot vectors 48.
        // Per particle: its own state 104 read, force and torque read-modified-written twice 96,
        // offsets 8. Partner data is counted as if it always came from memory: an upper bound on
        // the traffic, so the bound below is optimistic for a well-sorted list.
        const double pairs = list.pairs();
        const double bytes = pairs * (4 + 72 + 16 + 48 + 48 + 4 + 48) + n * (104 + 96 + 8);
        const double bound = n / (bytes / bandwidth);
        std::printf("%9.0f %6.1f %9.2f %10.2f %12.4e %14.4e %14.4e %10.2f\n", n, ratio, pairs / n,
                    2.0 * check.contacts / n, t, n / t, bound, (n / t) / bound);
      }
  }
  Kokkos::finalize();
  MPI_Finalize();
  return 0;
}
