#pragma once
//! Snapshots of the particles and their contacts in parallel HDF5, with an XDMF sidecar so that
//! ParaView opens the whole series directly (File > Open DIR/polydem.xmf, then a Point Gaussian
//! or Glyph filter scaled by `radius` draws the spheres).
//!
//! One file per snapshot, DIR/snapshot_STEP.h5 (STEP zero-padded to 10 digits), written
//! collectively by every rank of the communicator with MPI-IO: each rank writes its own rows at
//! the offset given by an exclusive scan of the rank counts, so the file holds every rank's
//! particles in rank order, each rank's in its current internal order (not sorted by id: use
//! /particles/id). Layout (SI units, N particles, M contacts):
//!
//!   /  attributes: format_version (int64), units = "SI", step (int64), time (s), timestep (s),
//!                  box_lo (3, m), box_length (3, m), strain_rate (3, 1/s, + = extension),
//!                  particles = N, contacts = M (int64)
//!   /particles/id                int64  N        global id
//!              position          double N×3      m (inside the periodic box)
//!              velocity          double N×3      m/s, streaming (relative to the affine field)
//!              angular_velocity  double N×3      rad/s
//!              radius            double N        m
//!              level             int32  N        size level of the neighbor search
//!              contacts          int32  N        contacts (overlap > 0) of the particle
//!              force             double N×3      N, total force of the last step
//!   /contacts/id_i, id_j         int64  M        global ids of the two particles
//!             normal_force       double M×3      N, normal part (F·n) n of the force on i
//!             normal_force_magnitude double M    N, F·n (> 0: compressive)
//!             tangential_force   double M×3      N, the rest of the force on i
//!             overlap            double M        m
//!             branch             double M×3      m, minimum image of x_i − x_j (from j to i)
//! The force on j is minus that on i; Σ_contacts F ⊗ branch / V is the contact stress
//! (compression positive). A contact between particles of two ranks is written by one of them.
//!
//! Every file appears atomically: written under a temporary name, flushed, closed, and after a
//! barrier renamed by rank 0. DIR/polydem.xmf (a temporal collection of every snapshot of the
//! series so far) is rewritten atomically by rank 0 after each snapshot.
#include <mpi.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "run/contact_module.hpp"
#include "run/simulation.hpp"
#include "physics/contact_forces.hpp"

namespace polydem::app {

//! Version of the snapshot layout above (attribute format_version).
constexpr std::int64_t kSnapshotFormatVersion = 1;

//! One snapshot of a series, as the XDMF sidecar lists it.
struct SnapshotInfo {
  std::int64_t step = 0;
  double time = 0.0;
  std::string file;  //!< name inside the directory
  std::int64_t particles = 0, contacts = 0;
};

class SnapshotWriter {
 public:
  //! A fresh series removes the snapshot files and the sidecar of an earlier run in `directory`;
  //! a continued one (restart) adopts them, and drops from the sidecar those at or after the
  //! step it next writes (they belong to the run being continued past).
  enum class Series { fresh, continued };

  //! Collective over `comm`; creates `directory` if needed.
  SnapshotWriter(std::string directory, MPI_Comm comm, Series series = Series::fresh);

  //! Writes DIR/snapshot_STEP.h5 and rewrites DIR/polydem.xmf; collective over the communicator.
  //! Returns the snapshot path.
  //! `contact_counts`: contacts per owned particle over all ranks (ContactModule::contact_counts);
  //! empty: counted from `contacts` alone (one rank).
  std::string write(const SimulationState& state, const physics::ContactForces& contacts,
                    Kokkos::View<int*, MemSpace> contact_counts = {});

  //! The snapshots the sidecar lists (kept on rank 0; other ranks hold none).
  const std::vector<SnapshotInfo>& series() const { return series_; }
  //! Step of the last write() of this writer (every rank), −1 before the first.
  std::int64_t last_written_step() const { return last_written_step_; }
  std::string xdmf_path() const { return directory_ + "/polydem.xmf"; }
  const std::string& directory() const { return directory_; }
  //! File name of the snapshot of `step` inside the directory.
  static std::string file_name(std::int64_t step);

 private:
  void write_xdmf() const;

  std::string directory_;
  MPI_Comm comm_;
  int rank_ = 0;
  std::vector<SnapshotInfo> series_;
  std::int64_t last_written_step_ = -1;
};

//! Writes a snapshot every `interval_steps` steps (and at the start of a run that begins on such
//! a step, unless that step was already written), with the contacts of `contacts`; and/or, when
//! a strain measure is given (the axial strain of a triaxial stage), every time it passes a
//! multiple of `strain_interval` (the first one at the strain where the run starts).
class SnapshotOutput : public StepModule {
 public:
  using StrainMeasure = std::function<double(const SimulationState&)>;
  //! interval_steps 0: by strain only (then `strain` and strain_interval > 0 are required).
  SnapshotOutput(std::shared_ptr<SnapshotWriter> writer, std::int64_t interval_steps,
                 std::shared_ptr<const ContactModule> contacts, StrainMeasure strain = {},
                 double strain_interval = 0.0);
  std::string name() const override { return "snapshot"; }
  void after_setup(SimulationState& state) override;
  void end_of_step(SimulationState& state) override;
  //! The snapshot's contacts are recomputed from the state (contact_records), velocities included.
  StepReads reads_of_step(const SimulationState& state) const override;

 private:
  void write_once(const SimulationState& state);

  bool strain_due(const SimulationState& state);

  std::shared_ptr<SnapshotWriter> writer_;
  std::int64_t interval_;
  std::shared_ptr<const ContactModule> contacts_;
  StrainMeasure strain_;
  double strain_interval_ = 0.0;
  long long strain_mark_ = 0;  //!< strain multiples passed at the last strain-triggered write
};

}  // namespace polydem::app
