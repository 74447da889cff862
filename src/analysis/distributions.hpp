#pragma once
//! Distributions at chosen strains: the PDF of normal contact forces N / <N> and the
//! connectivity histogram (particles with C contacts), summed over every rank, and the module
//! that writes them as CSV tables (long format, one block of rows per strain) when a triaxial
//! stage passes each requested axial strain.
//!
//!   DIR/force_distribution.csv   stage,step,axial_strain,contacts,mean_normal_force,
//!                                bin_lo,bin_hi,count,pdf
//!       bins of N/<N> of width `bin_width` from floor(min) to the largest; pdf = count /
//!       (contacts · bin_width), so Σ pdf · width = 1. N = F·n (> 0 compressive; damping can make
//!       a closing contact slightly tensile, which lands in bins below 0).
//!   DIR/connectivity.csv         stage,step,axial_strain,contacts_per_particle,particles,fraction
//!       C from 0 to the largest count; fraction of all particles.
//!
//! Both files are rewritten atomically at every write; a restart keeps the rows up to the
//! checkpoint's step and goes on.
#include <mpi.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "run/contact_module.hpp"
#include "run/simulation.hpp"

namespace polydem::app {

struct ForceHistogram {
  std::int64_t contacts = 0;
  double mean_normal_force = 0.0;  //!< <N> over all contacts (N)
  double bin_width = 0.1;          //!< in units of <N>
  double first_edge = 0.0;         //!< lower edge of bin 0, in units of <N> (a multiple of bin_width)
  std::vector<std::int64_t> counts;
  double pdf(std::size_t bin) const {
    return contacts > 0 ? static_cast<double>(counts[bin]) / (static_cast<double>(contacts) * bin_width) : 0.0;
  }
};

//! Histogram of N/<N> for the normal forces of this rank's contacts and those of every other rank
//! of `comm` (each contact is stored on one rank); collective, the same result on every rank.
ForceHistogram normal_force_histogram(const std::vector<double>& normal_forces, double bin_width, MPI_Comm comm);

//! counts[C] = particles with C contacts, over the owned particles of every rank; collective.
std::vector<std::int64_t> connectivity_histogram(const std::vector<int>& contacts_per_particle, MPI_Comm comm);

//! Writes both distributions each time `strain` passes one of `strains` (ascending; each once,
//! the first check at the start of the stage). Collective; rank 0 writes the files.
class DistributionOutput : public StepModule {
 public:
  using StrainMeasure = std::function<double(const SimulationState&)>;
  //! Keeps the rows already in the files up to `step_now` (earlier stages of this run, or of the
  //! run a restart continues; the driver removes the files at the start of a fresh run).
  DistributionOutput(std::string directory, std::vector<double> strains, double bin_width, int stage,
                     std::shared_ptr<const ContactModule> contacts, StrainMeasure strain, std::int64_t step_now);
  std::string name() const override { return "distributions"; }
  void after_setup(SimulationState& state) override;
  void resume(SimulationState& state) override;
  void end_of_step(SimulationState& state) override;
  //! The contact forces are recomputed from the state (contact_records), velocities included;
  //! the strain is the box's, already that of the step's end.
  StepReads reads_of_step(const SimulationState& state) const override {
    const bool write = next_ < strains_.size() && strain_(state) >= strains_[next_];
    return StepReads{false, write};
  }

  std::string force_path() const { return directory_ + "/force_distribution.csv"; }
  std::string connectivity_path() const { return directory_ + "/connectivity.csv"; }

 private:
  void check(const SimulationState& state);
  void write(const SimulationState& state, double strain);

  std::string directory_;
  std::vector<double> strains_;
  double bin_width_;
  int stage_;
  std::shared_ptr<const ContactModule> contacts_;
  StrainMeasure strain_;
  std::size_t next_ = 0;  //!< first strain of strains_ not yet written
  std::vector<std::string> force_rows_, connectivity_rows_;  //!< on rank 0
};

}  // namespace polydem::app
