// What T host threads can reach on this machine at all (issue 21, item 1): three loops with no
// polydem code in them, each timed at the thread count Kokkos was started with, so that a run at 1
// and one at 2 threads give the machine's own ceiling for the force pass's thread scaling.
//
//   build/perf/thread_ceiling --kokkos-threads=T [--rounds 5]
//
//   compute: a fixed number of square roots split over the threads (no memory traffic: the
//            ratio of the 1- and T-thread times is the cores' own scaling);
//   dram:    the STREAM triad a = b + 3 c over 3 x 160 MB (main-memory bandwidth, GB/s);
//   cache:   x = y + 3 z (+ 1e-300 x, so that no sweep can be dropped) on 1.5 MB per thread,
//            20 000 times (cache-resident: over the 1 MB L2 of a core, well inside the shared
//            32 MB L3 of this machine; GB/s of the four streams over all threads).
// Prints one line per round: "threads T compute_s S dram_GBps B cache_GBps C".
#include <Kokkos_Core.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

using Host = Kokkos::DefaultHostExecutionSpace;

}  // namespace

int main(int argc, char** argv) {
  Kokkos::initialize(argc, argv);
  {
    int rounds = 5;
    for (int a = 1; a + 1 < argc; ++a)
      if (std::strcmp(argv[a], "--rounds") == 0) rounds = std::atoi(argv[a + 1]);
    const int threads = Host().concurrency();
    const long work = 400000000L;
    const long n = 20000000L;
    const int block = 65536, sweeps = 20000;
    Kokkos::View<double*, Kokkos::HostSpace> a("a", n), b("b", n), c("c", n);
    Kokkos::View<double*, Kokkos::HostSpace> x("x", long(block) * threads), y("y", long(block) * threads),
        z("z", long(block) * threads);
    Kokkos::deep_copy(b, 1.0);
    Kokkos::deep_copy(c, 2.0);
    Kokkos::deep_copy(y, 1.0);
    Kokkos::deep_copy(z, 2.0);
    for (int r = 0; r < rounds; ++r) {
      auto t0 = std::chrono::steady_clock::now();
      double sum = 0.0;
      Kokkos::parallel_reduce(
          "compute", Kokkos::RangePolicy<Host>(0, work),
          [](const long k, double& s) { s += std::sqrt(1.0 + 1e-9 * static_cast<double>(k)); }, sum);
      const double compute_s = seconds_since(t0);
      t0 = std::chrono::steady_clock::now();
      for (int rep = 0; rep < 10; ++rep)
        Kokkos::parallel_for(
            "dram_triad", Kokkos::RangePolicy<Host>(0, n), [=](const long i) { a(i) = b(i) + 3.0 * c(i); });
      const double dram = 10.0 * 3.0 * 8.0 * static_cast<double>(n) / seconds_since(t0) / 1e9;
      t0 = std::chrono::steady_clock::now();
      // One index per thread: each thread sweeps its own 1.5 MB, so the data stay in the caches.
      Kokkos::parallel_for(
          "cache_triad", Kokkos::RangePolicy<Host, Kokkos::Schedule<Kokkos::Static>>(0, threads), [=](const int t) {
            const long lo = long(t) * block, hi = lo + block;
            for (int s = 0; s < sweeps; ++s)
              for (long i = lo; i < hi; ++i) x(i) = y(i) + 3.0 * z(i) + 1e-300 * x(i);  // x read too: 4 streams
          });
      const double cache = 4.0 * 8.0 * double(block) * sweeps * threads / seconds_since(t0) / 1e9;
      std::printf("threads %d compute_s %.4f dram_GBps %.1f cache_GBps %.1f (check %.6g)\n", threads, compute_s, dram,
                  cache, sum + a(7) + x(11));
    }
  }
  Kokkos::finalize();
  return 0;
}
