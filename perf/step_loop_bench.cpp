// Full-step throughput of one process (issue 9; the GPU benchmark of perf/gpu_check.sh): polydem's
// time step exactly as a run stage takes it (app::Simulation with the ContactModule and a one-rank
// GhostExchange, as app/driver.cpp sets them up): half kick and drift, box deformation and affine
// remap, the rebuild criterion and, when due, the rebuild (locality sort, multi-level list, history
// transfer), Hertz–Mindlin forces with tangential history, the second half kick and the safety
// check every 100 steps. Left out: thermo, diagnostics and output modules (off in step_bench's
// deck too, but for one thermo line at the end).
//
//   build/perf/step_loop_bench --data FILE [--n 1e5,1e6,1e7] [--steps 1000,400,100] [--warmup 20]
//        [--max-seconds 60] [--skin 0.2] [--rate-i 1e-2] [--method multi] [--psd log] [--csv FILE]
//        [--assembly automatic|serial|lanes|blocks|gather] [--blocks 0]
//
// --data: a periodic packing (LAMMPS data file, atom_style sphere; perf/data/A10.n2000.data, the
// paper's A10 sample compressed to p' = 100 kPa), tiled by its period to the nearest N of each
// --n (a tiled periodic packing is the same packing: every contact and force repeats).
// As perf/step_bench.sh: mu = 0.3, e = 0.5, no tangential damping, G = 29 GPa, nu = 0.2, the
// automatic time step, skin = --skin d_min, constant-volume deformation (z shortening at the
// axial rate of I_dmax = --rate-i for p' = 100 kPa, x and y lengthening at half of it).
// --assembly: how the host force pass assembles the pair shares (physics/contact_forces.hpp; the
// same bits each way); --blocks: the blocks assembly's block count (0: one per thread, sized by
// measured speed; B > 0: B equal blocks, taken dynamically).
// --steps: one count for every N or one per N; a size stops early (at a 100-step boundary) once
// its timed loop passes --max-seconds. Prints one line per N and appends a row per N to --csv
// (the step_bench.csv columns, then the time split and more). Like step_bench's 300-1000 step
// runs, short runs may see no rebuild after the set-up one: "build_seconds" is the wall time of
// the last list build (locality sort, levels, list, history transfer; fenced), for the cost of one.
#include <Kokkos_Core.hpp>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <memory>
#include <string>
#include <vector>

#include "run/contact_module.hpp"
#include "io/lammps_data.hpp"
#include "run/simulation.hpp"
#include "bench_options.hpp"
#include "comm/decomposition.hpp"
#include "comm/ghost_exchange.hpp"
#include "core/fenced_clock.hpp"
#include "physics/hertz_mindlin.hpp"
#include "physics/material.hpp"

using namespace polydem;

namespace {

using bench::parse_list;

//! Tile counts (nx >= ny >= nz, within one of each other) whose product times `base` is nearest `target`.
std::array<int, 3> tile_counts(double target, std::size_t base) {
  const double k = target / static_cast<double>(base);
  const int t = std::max(1, static_cast<int>(std::lround(std::cbrt(k))));
  std::array<int, 3> best{1, 1, 1};
  double best_error = 1e300;
  for (int nx = std::max(1, t - 1); nx <= t + 1; ++nx)
    for (int ny = std::max(1, t - 1); ny <= nx; ++ny)
      for (int nz = std::max(1, t - 1); nz <= ny; ++nz) {
        const double error = std::fabs(static_cast<double>(nx) * ny * nz - k);
        if (error < best_error) best_error = error, best = {nx, ny, nz};
      }
  return best;
}

//! The packing repeated counts[d] times along each axis (ids of copy c: id + c * max_id).
app::LammpsData tile(const app::LammpsData& in, const std::array<int, 3>& counts) {
  const HostParticles& p = in.particles;
  const std::size_t n0 = p.size(), copies = static_cast<std::size_t>(counts[0]) * counts[1] * counts[2];
  GlobalId max_id = 0;
  for (GlobalId id : p.id) max_id = std::max(max_id, id);
  app::LammpsData out;
  out.box = in.box;
  for (int d = 0; d < 3; ++d) out.box.length[d] = in.box.length[d] * counts[d];
  HostParticles& q = out.particles;
  q.resize(n0 * copies);
  std::size_t c = 0, k = 0;
  for (int i = 0; i < counts[0]; ++i)
    for (int j = 0; j < counts[1]; ++j)
      for (int l = 0; l < counts[2]; ++l, ++c) {
        const double shift[3] = {i * in.box.length[0], j * in.box.length[1], l * in.box.length[2]};
        for (std::size_t a = 0; a < n0; ++a, ++k) {
          q.id[k] = p.id[a] + static_cast<GlobalId>(c) * max_id;
          for (int d = 0; d < 3; ++d) q.position[k][d] = p.position[a][d] + shift[d];
          q.velocity[k] = p.velocity[a];
          q.angular_velocity[k] = p.angular_velocity[a];
          q.force[k] = Vec3{{0.0, 0.0, 0.0}};
          q.torque[k] = Vec3{{0.0, 0.0, 0.0}};
          q.radius[k] = p.radius[a];
          q.mass[k] = p.mass[a];
          q.inertia[k] = p.inertia[a];
          q.level[k] = 0;
          q.flags[k] = p.flags[a];
        }
      }
  out.type.assign(q.size(), 1);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  Kokkos::initialize(argc, argv);
  int status = 0;
  {
    std::string data, method = "multi", csv, psd = "log", assembly = "automatic";
    int blocks = 0;
    std::vector<double> sizes{1e5, 1e6, 1e7}, steps_list{1000, 400, 100};
    int warmup = 20;
    double max_seconds = 60.0, skin_fraction = 0.2, rate_i = 1e-2;
    for (int a = 1; a + 1 < argc; a += 2) {
      const std::string key = argv[a], value = argv[a + 1];
      if (key == "--data") data = value;
      else if (key == "--n") sizes = parse_list(value);
      else if (key == "--steps") steps_list = parse_list(value);
      else if (key == "--warmup") warmup = std::stoi(value);
      else if (key == "--max-seconds") max_seconds = std::stod(value);
      else if (key == "--skin") skin_fraction = std::stod(value);
      else if (key == "--rate-i") rate_i = std::stod(value);
      else if (key == "--method") method = value;
      else if (key == "--psd") psd = value;
      else if (key == "--csv") csv = value;
      else if (key == "--assembly") assembly = value;
      else if (key == "--blocks") blocks = std::stoi(value);
      else {
        std::fprintf(stderr, "step_loop_bench: unknown option %s\n", key.c_str());
        status = 2;
      }
    }
    int ranks = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    if (data.empty() || ranks != 1 || steps_list.empty() || (steps_list.size() != 1 && steps_list.size() != sizes.size())) {
      std::fprintf(stderr, "step_loop_bench: needs --data FILE, one rank, and one --steps count or one per --n\n");
      status = 2;
    }
    std::FILE* out = nullptr;
    if (status == 0 && !csv.empty()) {
      out = std::fopen(csv.c_str(), "a");
      if (out && std::ftell(out) == 0)
        std::fprintf(out, "code,method,psd,size_ratio,n,ranks,threads,steps,seconds,particle_steps_per_second,"
                          "neighbor,force,comm,other,rebuilds,backend,setup_seconds,build_seconds,pairs_per_particle,"
                          "contacts_per_particle\n");
    }
    const app::LammpsData base = status == 0 ? app::read_lammps_data(data) : app::LammpsData{};
    if (status == 0)
      std::printf("# step_loop_bench: %s (concurrency %d), %s: %zu particles, tiled; %s search, skin %.3g d_min, "
                  "I_dmax %.3g\n",
                  ExecSpace::name(), ExecSpace().concurrency(), data.c_str(), base.particles.size(), method.c_str(),
                  skin_fraction, rate_i);
    for (std::size_t s = 0; status == 0 && s < sizes.size(); ++s) {
      const std::array<int, 3> counts = tile_counts(sizes[s], base.particles.size());
      app::LammpsData tiled = tile(base, counts);
      const HostParticles& h = tiled.particles;
      double d_min = 1e300, d_max = 0.0, m_min = 1e300;
      for (std::size_t i = 0; i < h.size(); ++i) {
        d_min = std::min(d_min, 2.0 * h.radius[i]);
        d_max = std::max(d_max, 2.0 * h.radius[i]);
        m_min = std::min(m_min, h.mass[i]);
      }
      const physics::ElasticMaterial material{29e9, 0.2};
      const double density = h.mass[0] / (4.0 / 3.0 * 3.14159265358979323846 * std::pow(h.radius[0], 3));
      const double rate = rate_i / d_max / std::sqrt(density / 1e5);
      app::SimulationState state;
      state.box = tiled.box;
      state.box.strain_rate = Vec3{{0.5 * rate, 0.5 * rate, -rate}};
      state.timestep = physics::automatic_timestep(material, m_min, 0.5 * d_max);
      state.comm = MPI_COMM_WORLD;
      state.particles.copy_from_host(h);
      const long long n = static_cast<long long>(h.size());
      tiled = app::LammpsData();  // host copy no longer needed

      app::ContactSettings settings;
      settings.method = method;
      settings.skin = skin_fraction * d_min;
      auto contacts = std::make_shared<app::ContactModule>(
          settings, physics::make_hertz_mindlin_params(material, 0.5, 0.0, 0.3));
      contacts->set_exchange(
          std::make_shared<comm::GhostExchange>(comm::Decomposition(MPI_COMM_WORLD, {0, 0, 0}, state.box), false));
      app::Simulation sim(std::move(state), IntegratorSettings{});
      const std::map<std::string, physics::Assembly> assemblies{
          {"automatic", physics::Assembly::automatic}, {"serial", physics::Assembly::serial},
          {"lanes", physics::Assembly::lanes},         {"blocks", physics::Assembly::blocks},
          {"gather", physics::Assembly::gather}};
      if (!assemblies.count(assembly)) throw std::runtime_error("--assembly: unknown '" + assembly + "'");
      contacts->forces().set_assembly(assemblies.at(assembly));
      contacts->forces().set_block_count(blocks);
      sim.add_module(contacts);
      const std::int64_t steps = static_cast<std::int64_t>(steps_list.size() == 1 ? steps_list[0] : steps_list[s]);
      try {
        FencedClock clock;
        sim.setup();
        const double setup_seconds = clock.lap();
        sim.run(warmup);
        const PhaseTimes before = contacts->phase_times();
        const long long rebuilds_before = contacts->rebuilds();
        clock.restart();
        double seconds = 0.0;
        std::int64_t done = 0;
        while (done < steps && seconds < max_seconds) {
          // (runs of 100 steps: the last step of a run keeps every output, as at a thermo line)
          const std::int64_t taken = sim.run(std::min<std::int64_t>(100, steps - done));
          Kokkos::fence();
          seconds += clock.lap();
          done += taken;
          if (taken == 0) break;
        }
        const PhaseTimes after = contacts->phase_times();
        const double neighbor = after.neighbor - before.neighbor, force = after.force - before.force,
                     comm_s = after.comm - before.comm;
        const double other = std::max(0.0, seconds - neighbor - force - comm_s);
        const long long rebuilds = contacts->rebuilds() - rebuilds_before;
        const physics::ContactCheck check = contacts->global_check(sim.state());
        const double pairs = contacts->forces().list().pairs();
        const double build_seconds = contacts->search().stats().build_seconds;  // the last list build
        const double rate_ps = static_cast<double>(n) * static_cast<double>(done) / seconds;
        std::printf("  N %lld (%d x %d x %d tiles): %lld steps in %.4g s, %.4g particle-steps/s; neighbor %.3g / "
                    "force %.3g / comm %.3g / other %.3g s, %lld rebuilds; set-up %.3g s (list build %.3g s); %.2f pairs, "
                    "%.2f contacts per particle; dt %.4g s",
                    n, counts[0], counts[1], counts[2], static_cast<long long>(done), seconds, rate_ps, neighbor, force,
                    comm_s, other, rebuilds, setup_seconds, build_seconds, pairs / n, 2.0 * check.contacts / n,
                    sim.state().timestep);
        if (contacts->forces().assembly_in_use() == physics::Assembly::blocks)
          std::printf("; %.1f %% of the slots' shares listed (blocks assembly)",
                      100.0 * static_cast<double>(contacts->forces().listed_shares()) / pairs);
        if (contacts->forces().assembly_in_use() == physics::Assembly::blocks && blocks <= 0) {
          std::printf("; block shares");
          for (const double share : contacts->forces().block_shares()) std::printf(" %.3f", share);
        }
        std::printf("\n");
        std::fflush(stdout);
        if (out) {
          std::fprintf(out, "polydem,%s,%s,%.4g,%lld,1,%d,%lld,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%lld,%s,%.6g,%.6g,%.4f,%.4f\n",
                       method.c_str(), psd.c_str(), d_max / d_min, n, ExecSpace().concurrency(),
                       static_cast<long long>(done), seconds, rate_ps, neighbor, force, comm_s, other, rebuilds,
                       ExecSpace::name(), setup_seconds, build_seconds, pairs / n, 2.0 * check.contacts / n);
          std::fflush(out);
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "step_loop_bench: N %lld: %s\n", n, e.what());
        status = 1;
      }
    }
    if (out) std::fclose(out);
  }
  Kokkos::finalize();
  MPI_Finalize();
  return status;
}
