#include "analysis/distributions.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/time_series_file.hpp"
#include "physics/contact_statistics.hpp"

namespace polydem::app {

namespace {

int rank_of(MPI_Comm comm) {
  int rank = 0;
  if (comm != MPI_COMM_NULL) MPI_Comm_rank(comm, &rank);
  return rank;
}

void sum_in_place(std::vector<std::int64_t>& v, MPI_Comm comm) {
  if (comm == MPI_COMM_NULL) return;
  MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_INT64_T, MPI_SUM, comm);
}

template <class T>
T reduce(T value, MPI_Datatype type, MPI_Op op, MPI_Comm comm) {
  if (comm != MPI_COMM_NULL) MPI_Allreduce(MPI_IN_PLACE, &value, 1, type, op, comm);
  return value;
}

template <class View>
std::vector<typename View::non_const_value_type> to_vector(const View& view) {
  const auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), view);
  return std::vector<typename View::non_const_value_type>(host.data(), host.data() + host.extent(0));
}

void rewrite(const std::string& path, const std::string& header, const std::vector<std::string>& rows) {
  AtomicFile file(path);
  file.stream() << header << "\n";
  for (const std::string& row : rows) file.stream() << row << "\n";
  file.commit();
}

}  // namespace

ForceHistogram normal_force_histogram(const std::vector<double>& normal_forces, double bin_width, MPI_Comm comm) {
  ForceHistogram h;
  h.bin_width = bin_width;
  double sum = 0.0, lowest = 0.0, highest = 0.0;
  for (double n : normal_forces) {
    sum += n;
    lowest = std::min(lowest, n);
    highest = std::max(highest, n);
  }
  h.contacts = reduce<std::int64_t>(static_cast<std::int64_t>(normal_forces.size()), MPI_INT64_T, MPI_SUM, comm);
  sum = reduce(sum, MPI_DOUBLE, MPI_SUM, comm);
  lowest = reduce(lowest, MPI_DOUBLE, MPI_MIN, comm);
  highest = reduce(highest, MPI_DOUBLE, MPI_MAX, comm);
  if (h.contacts == 0 || sum <= 0.0) return h;
  h.mean_normal_force = sum / static_cast<double>(h.contacts);
  // Bin k holds [first_edge + k w, first_edge + (k + 1) w); the largest value opens the last bin.
  const double first_bin = std::floor(lowest / h.mean_normal_force / bin_width);
  h.first_edge = first_bin * bin_width;
  const auto bin_of = [&](double n) {
    return static_cast<std::size_t>(std::max(0.0, std::floor(n / h.mean_normal_force / bin_width) - first_bin));
  };
  h.counts.assign(bin_of(highest) + 1, 0);
  for (double n : normal_forces) ++h.counts[std::min(bin_of(n), h.counts.size() - 1)];
  sum_in_place(h.counts, comm);
  return h;
}

std::vector<std::int64_t> connectivity_histogram(const std::vector<int>& contacts_per_particle, MPI_Comm comm) {
  int largest = 0;
  for (int c : contacts_per_particle) largest = std::max(largest, c);
  largest = reduce(largest, MPI_INT, MPI_MAX, comm);
  std::vector<std::int64_t> counts(static_cast<std::size_t>(largest) + 1, 0);
  for (int c : contacts_per_particle) ++counts[static_cast<std::size_t>(c)];
  sum_in_place(counts, comm);
  return counts;
}

DistributionOutput::DistributionOutput(std::string directory, std::vector<double> strains, double bin_width,
                                       int stage, std::shared_ptr<const ContactModule> contacts,
                                       StrainMeasure strain, std::int64_t step_now)
    : directory_(std::move(directory)), strains_(std::move(strains)), bin_width_(bin_width), stage_(stage),
      contacts_(std::move(contacts)), strain_(std::move(strain)) {
  std::sort(strains_.begin(), strains_.end());
  // Earlier stages' rows (this stage's at step_now: written again by a restart's setup).
  const RowsToKeep keep{1, step_now, 0, stage_ - 1};
  force_rows_ = csv_rows_up_to(force_path(), keep);
  connectivity_rows_ = csv_rows_up_to(connectivity_path(), keep);
}

// After the set-up force pass: the contact forces are those of the current state.
void DistributionOutput::after_setup(SimulationState& state) { check(state); }

void DistributionOutput::resume(SimulationState& state) {
  // The strains passed before the checkpoint were written then (their rows were kept).
  const double now = strain_(state);
  while (next_ < strains_.size() && now >= strains_[next_]) ++next_;
}

void DistributionOutput::end_of_step(SimulationState& state) { check(state); }

void DistributionOutput::check(const SimulationState& state) {
  if (next_ >= strains_.size()) return;
  const double now = strain_(state);  // every rank has the same box, so the same decision
  if (now < strains_[next_]) return;
  while (next_ < strains_.size() && now >= strains_[next_]) ++next_;
  write(state, now);
}

void DistributionOutput::write(const SimulationState& state, double strain) {
  contacts_->refresh_ghosts(state);
  const physics::ContactRecords records = contacts_->forces().contact_records(state.particles, state.box);
  const ForceHistogram forces =
      normal_force_histogram(to_vector(physics::normal_force_magnitudes(records)), bin_width_, state.comm);
  std::vector<int> counts = to_vector(contacts_->contact_counts(state));
  counts.resize(state.particles.size());  // owned particles only
  const std::vector<std::int64_t> connectivity = connectivity_histogram(counts, state.comm);
  if (rank_of(state.comm) != 0) return;

  std::int64_t particles = 0;
  for (std::int64_t c : connectivity) particles += c;
  std::ostringstream prefix;
  prefix.precision(10);
  prefix << stage_ << "," << state.step << "," << strain + 0.0;  // + 0.0: no "-0" at the start
  for (std::size_t k = 0; k < forces.counts.size(); ++k) {
    std::ostringstream row;
    row.precision(10);
    const double lo = forces.first_edge + static_cast<double>(k) * bin_width_;
    row << prefix.str() << "," << forces.contacts << "," << forces.mean_normal_force << "," << lo << ","
        << lo + bin_width_ << "," << forces.counts[k] << "," << forces.pdf(k);
    force_rows_.push_back(row.str());
  }
  for (std::size_t c = 0; c < connectivity.size(); ++c) {
    std::ostringstream row;
    row.precision(10);
    row << prefix.str() << "," << c << "," << connectivity[c] << ","
        << (particles > 0 ? static_cast<double>(connectivity[c]) / static_cast<double>(particles) : 0.0);
    connectivity_rows_.push_back(row.str());
  }
  rewrite(force_path(), "stage,step,axial_strain,contacts,mean_normal_force,bin_lo,bin_hi,count,pdf", force_rows_);
  rewrite(connectivity_path(), "stage,step,axial_strain,contacts_per_particle,particles,fraction", connectivity_rows_);
}

}  // namespace polydem::app
