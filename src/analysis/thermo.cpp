#include "analysis/thermo.hpp"

#include "analysis/progress.hpp"
#include "io/atomic_file.hpp"
#include "run/rank_reduce.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <iomanip>
#include <iostream>

namespace polydem::app {

ThermoValues compute_thermo(const Particles& p, MPI_Comm comm) {
  auto v = p.velocity;
  auto w = p.angular_velocity;
  auto m = p.mass;
  auto inertia = p.inertia;
  double ke_t = 0.0, ke_r = 0.0, px = 0.0, py = 0.0, pz = 0.0;
  Kokkos::parallel_reduce(
      "polydem::thermo", Kokkos::RangePolicy<ExecSpace>(0, p.size()),
      KOKKOS_LAMBDA(const int i, double& kt, double& kr, double& mx, double& my, double& mz) {
        kt += 0.5 * m(i) * (v(i, 0) * v(i, 0) + v(i, 1) * v(i, 1) + v(i, 2) * v(i, 2));
        kr += 0.5 * inertia(i) * (w(i, 0) * w(i, 0) + w(i, 1) * w(i, 1) + w(i, 2) * w(i, 2));
        mx += m(i) * v(i, 0);
        my += m(i) * v(i, 1);
        mz += m(i) * v(i, 2);
      },
      ke_t, ke_r, px, py, pz);
  ThermoValues out;
  out.kinetic_translational = ke_t;
  out.kinetic_rotational = ke_r;
  out.momentum = Vec3{{px, py, pz}};
  sum_over_ranks(comm, out);
  return out;
}

ThermoOutput::ThermoOutput(std::int64_t interval, const std::string& csv_path, std::int64_t stage_first_step,
                           std::int64_t stage_steps, bool print, ThermoColumns extra,
                           std::shared_ptr<TimeSeriesFile> series)
    : interval_(interval), first_step_(stage_first_step), stage_steps_(stage_steps), print_(print),
      extra_(std::move(extra)), series_(std::move(series)), tty_(print && stdout_is_terminal()) {
  names_ = {"step", "time", "kinetic_translational", "kinetic_rotational", "volume"};
  names_.insert(names_.end(), extra_.names.begin(), extra_.names.end());
  for (std::size_t k = 0; k < extra_.names.size(); ++k)
    if (extra_.terminal.empty() ||
        std::find(extra_.terminal.begin(), extra_.terminal.end(), extra_.names[k]) != extra_.terminal.end())
      terminal_.push_back(k);
  if (!csv_path.empty()) {
    csv_path_ = csv_path;
    const bool fresh = !std::ifstream(csv_path).good();
    errno = 0;
    csv_.open(csv_path, std::ios::app);
    if (!csv_) throw_write_error("open", csv_path, errno);
    if (fresh) {
      for (std::size_t k = 0; k < names_.size(); ++k) csv_ << (k ? "," : "") << names_[k];
      csv_ << "\n";
    }
    csv_ << std::setprecision(12);
  }
}

void ThermoOutput::check_csv() const {
  if (!csv_) throw_write_error("write", csv_path_, errno);
}

void ThermoOutput::setup(SimulationState& state) { resume(state); }

// After the set-up force pass: the stage's first row has its forces, stresses and unbalanced
// force (before it, a loaded packing showed p = 0).
void ThermoOutput::after_setup(SimulationState& state) {
  if (state.step == first_step_) write(state);
}

void ThermoOutput::resume(SimulationState& state) {
  start_ = last_progress_ = std::chrono::steady_clock::now();
  steps_from_ = stage_steps_ > 0 ? static_cast<double>(state.step - first_step_) / static_cast<double>(stage_steps_) : 0.0;
  measure_from_ = end_.kind == StageEnd::Kind::measure && end_.fraction ? end_.fraction(state) : 0.0;
  print_header();
}

std::optional<double> stage_eta(const StageEnd& end, const StageProgress& p) {
  if (end.kind == StageEnd::Kind::unforeseeable) return std::nullopt;
  std::optional<double> eta = eta_seconds(p.elapsed, p.steps_from, p.steps_now);
  if (end.kind == StageEnd::Kind::measure) {
    const std::optional<double> by_measure = eta_seconds(p.elapsed, p.measure_from, p.measure_now);
    if (by_measure && (!eta || *by_measure < *eta)) eta = by_measure;
    if (eta && end.wall_seconds > 0.0) eta = std::min(*eta, std::max(0.0, end.wall_seconds - p.elapsed));
  }
  return eta;
}

void ThermoOutput::print_header() const {
  if (print_) {
    std::printf("%12s %14s %14s %14s %14s", "step", "time", "ke_trans", "ke_rot", "volume");
    for (std::size_t k : terminal_) std::printf(" %14s", extra_.names[k].c_str());
    std::printf("\n");
  }
}

void ThermoOutput::write(const SimulationState& state) {
  const ThermoValues t = compute_thermo(state.particles, state.comm);
  const std::vector<double> extra = extra_.values ? extra_.values(state) : std::vector<double>{};
  if (print_) {
    if (tty_) std::printf("\r\033[K");
    std::printf("%12lld %14.6e %14.6e %14.6e %14.6e", static_cast<long long>(state.step), state.time,
                t.kinetic_translational, t.kinetic_rotational, state.box.volume());
    for (std::size_t k : terminal_) std::printf(" %14.6g", extra[k]);
    std::printf("\n");
    std::fflush(stdout);
  }
  if (csv_.is_open()) {
    errno = 0;
    csv_ << state.step << "," << state.time << "," << t.kinetic_translational << "," << t.kinetic_rotational
         << "," << state.box.volume();
    for (double v : extra) csv_ << "," << v;
    csv_ << "\n";
    csv_.flush();
    check_csv();
  }
  if (series_) {
    std::vector<double> row{static_cast<double>(state.step), state.time, t.kinetic_translational,
                            t.kinetic_rotational, state.box.volume()};
    row.insert(row.end(), extra.begin(), extra.end());
    series_->append(names_, row);
    series_->write_if_due();
  }
}

void ThermoOutput::end_of_step(SimulationState& state) {
  if ((state.step - first_step_) % interval_ == 0) write(state);
  if (!tty_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_progress_ < std::chrono::seconds(1)) return;
  last_progress_ = now;
  StageProgress p;
  p.elapsed = std::chrono::duration<double>(now - start_).count();
  const long long done = static_cast<long long>(state.step - first_step_);
  p.steps_from = steps_from_;
  p.steps_now = stage_steps_ > 0 ? static_cast<double>(done) / static_cast<double>(stage_steps_) : 1.0;
  std::printf("\r\033[K");
  if (end_.kind == StageEnd::Kind::steps) {
    std::printf("  step %lld/%lld (%.0f%%)", done, static_cast<long long>(stage_steps_), 100.0 * p.steps_now);
  } else if (end_.kind == StageEnd::Kind::measure) {
    p.measure_from = measure_from_;
    p.measure_now = end_.fraction ? end_.fraction(state) : 0.0;
    std::printf("  step %lld (max %lld), %s %.0f%%", done, static_cast<long long>(stage_steps_),
                end_.measure_name.c_str(), 100.0 * std::max(0.0, p.measure_now));
  } else {
    std::printf("  step %lld (max %lld)", done, static_cast<long long>(stage_steps_));
  }
  std::printf("  elapsed %.0f s", p.elapsed);
  if (const std::optional<double> eta = stage_eta(end_, p)) {
    std::printf("  ETA %.0f s", *eta);
  } else if (end_.kind == StageEnd::Kind::unforeseeable) {
    // A servo ends at equilibrium, which no rate foretells; max_steps bounds it.
    const std::optional<double> bound = eta_seconds(p.elapsed, p.steps_from, p.steps_now);
    if (bound) std::printf("  ETA unknown (ends at equilibrium; max_steps in %.0f s)", *bound);
    else std::printf("  ETA unknown (ends at equilibrium)");
  } else {
    std::printf("  ETA unknown");
  }
  std::fflush(stdout);
}

}  // namespace polydem::app
