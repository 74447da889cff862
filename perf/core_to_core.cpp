// What sharing data between two cores costs on this machine (issue 21, item 1), with no polydem
// code in it: threads of one process share every line they write, ranks do not.
//
//   build/perf/core_to_core [--cpus A B] [--ping-pong]   (default: CPUs 0 and 1; --ping-pong:
//                                                         that line alone, in 0.1 s)
//
//   ping-pong: one cache line bounced between a thread on CPU A and one on CPU B, 200 000 round
//              trips, each timed: min, median, p99 and mean in ns, and the trips over 10 us (a
//              descheduled vCPU, or another process on the CPU).
//   gaps:      a thread reading the clock as fast as it can, alone on A, then on A and B at once:
//              the share of 1 s in gaps over 50 us (time the thread did not run).
//   chase:     dependent loads over a random cycle of cache lines (no prefetcher helps), the lines
//              last written by the reading core or by the other one, from 256 KB to 64 MB: what a
//              gather pays when another core wrote its data (from that core's L2, or from L3).
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

void pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
}

alignas(64) std::atomic<long> ball{0};

void ping_pong(int a, int b) {
  const long trips = 200000;
  std::vector<double> ns(trips);
  ball = 0;
  std::thread partner([&] {
    pin_to(b);
    for (long i = 0; i < trips; ++i) {
      while (ball.load(std::memory_order_acquire) != 2 * i + 1) {
      }
      ball.store(2 * i + 2, std::memory_order_release);
    }
  });
  pin_to(a);
  for (long i = 0; i < trips; ++i) {
    const auto t0 = Clock::now();
    ball.store(2 * i + 1, std::memory_order_release);
    while (ball.load(std::memory_order_acquire) != 2 * i + 2) {
    }
    ns[i] = seconds(Clock::now() - t0) * 1e9;
  }
  partner.join();
  const double total = std::accumulate(ns.begin(), ns.end(), 0.0);
  const long slow = std::count_if(ns.begin(), ns.end(), [](double x) { return x > 1e4; });
  std::sort(ns.begin(), ns.end());
  std::printf("ping-pong CPU %d <-> %d: round trip min %.0f ns, median %.0f, p99 %.0f, mean %.0f; %ld of %ld over 10 us\n",
              a, b, ns[0], ns[trips / 2], ns[trips * 99 / 100], total / trips, slow, trips);
}

double gap_share(int cpu, double span) {
  pin_to(cpu);
  const auto start = Clock::now();
  auto last = start;
  double lost = 0.0;
  for (;;) {
    const auto now = Clock::now();
    const double d = seconds(now - last);
    if (d > 50e-6) lost += d;
    last = now;
    if (seconds(now - start) > span) break;
  }
  return lost / span;
}

void gaps(int a, int b) {
  const double alone = gap_share(a, 1.0);
  double on_b = 0.0;
  std::thread other([&] { on_b = gap_share(b, 1.0); });
  const double on_a = gap_share(a, 1.0);
  other.join();
  std::printf("gaps over 50 us: CPU %d alone %.2f %% of 1 s; both busy: CPU %d %.2f %%, CPU %d %.2f %%\n", a,
              100 * alone, a, 100 * on_a, b, 100 * on_b);
}

struct alignas(64) Line {
  std::size_t next;
  double payload[7];
};

void chase(int a, int b) {
  for (const std::size_t kb : {256, 1024, 4096, 16384, 65536}) {
    const std::size_t n = kb * 1024 / sizeof(Line);
    std::vector<Line> lines(n);
    std::vector<std::size_t> cycle(n);
    std::iota(cycle.begin(), cycle.end(), 0);
    std::shuffle(cycle.begin() + 1, cycle.end(), std::mt19937(2));
    for (std::size_t k = 0; k < n; ++k) lines[cycle[k]].next = cycle[(k + 1) % n];
    const auto write_all = [&] {
      for (auto& l : lines) l.payload[0] += 1.0;
    };
    std::size_t end = 0;
    const auto walk = [&] {
      const auto t0 = Clock::now();
      std::size_t i = 0;
      for (std::size_t k = 0; k < n; ++k) i = lines[i].next;
      end += i;
      return seconds(Clock::now() - t0) / n * 1e9;
    };
    pin_to(a);
    double own = 1e30, other = 1e30;
    for (int rep = 0; rep < 8; ++rep) {
      write_all();
      own = std::min(own, walk());
      std::thread writer([&] {
        pin_to(b);
        write_all();
      });
      writer.join();
      other = std::min(other, walk());
    }
    std::printf("chase %6zu KB: lines written by CPU %d %.1f ns a load, by CPU %d %.1f ns (%.1fx)%s\n", kb, a, own, b,
                other, other / own, end == 1 ? " " : "");
  }
}

}  // namespace

int main(int argc, char** argv) {
  int a = 0, b = 1;
  bool only_ping_pong = false;
  for (int k = 1; k < argc; ++k) {
    if (std::strcmp(argv[k], "--ping-pong") == 0) {
      only_ping_pong = true;
    } else if (std::strcmp(argv[k], "--cpus") == 0 && k + 2 < argc) {
      a = std::atoi(argv[k + 1]);
      b = std::atoi(argv[k + 2]);
      k += 2;
    } else {
      std::fprintf(stderr, "usage: core_to_core [--cpus A B] [--ping-pong]\n");
      return 2;
    }
  }
  ping_pong(a, b);
  if (only_ping_pong) return 0;
  gaps(a, b);
  chase(a, b);
  return 0;
}
