#pragma once
//! Checkpoint and restart: everything needed to continue a run bitwise, in one HDF5 file.
//!
//! A checkpoint holds the particles in their current internal order (every per-particle array,
//! force and torque included, since the first half kick after a restart uses them), the box with
//! its strain rate, step, time and timestep, the contact module's neighbor list with the
//! tangential history parallel to its slots, the rebuild criterion's reference state, friction,
//! the neighbor search's method, level count and skin, and an opaque block of named numbers and
//! strings for the driver's stage and servo state.
//!
//! Files: DIR/checkpoint_STEP.h5 (STEP zero-padded), each written under a temporary name,
//! flushed, fsync'ed and renamed; then DIR/latest (one line: the newest file's name) is replaced
//! atomically; then all but the newest `keep` checkpoints are deleted. A write killed at any
//! point leaves `latest` naming a complete checkpoint.
//!
//! Several ranks: the writer gathers every rank's owned particles to rank 0 (rank by rank, each in
//! its order; /particles/rank_counts says where each rank's run starts), with the tangential
//! history as pair records (/records: carrier id, partner id, value; see core/pair_records.hpp),
//! and rank 0 writes the one file. No neighbor list is stored then: the run rebuilds its lists
//! right after each checkpoint (ContactModule::request_rebuild) and the restart does the same, so
//! that on the same rank count and threads the continuation is bitwise. On another rank count
//! the particles are dealt out by position and the records follow their carriers: the same
//! physics, with sums in another order. One-rank checkpoints keep the list (bitwise restart
//! without a rebuild) and carry the records too, so they restart on several ranks as well.
//!
//! Layout (format_version 2): root attributes format_version, ranks, particles (count), step, time,
//! timestep, friction, box_lo, box_length, strain_rate, content_checksum; groups /particles
//! (id, position, velocity, angular_velocity, force, torque, radius, mass, inertia, level,
//! flags, rank_counts), /neighbor (offsets, neighbors, tangential_history, rank_levels;
//! attributes method, levels, skin, cutoff_skin), /records (carrier, partner, value), /rebuild (reference_position; attributes box_lo, box_length, strain_rate, skin,
//! max_cutoff, builds), /extras (number_keys, number_values, string_keys, string_values).
//!
//! Continuing exactly: restore into a ContactModule made with the checkpoint's method, skin and
//! level count, build the Simulation from the restored state, and run on WITHOUT
//! Simulation::setup() for the interrupted stage: the set-up force pass recomputes sliding
//! contacts' forces with a last-bit difference, whereas the saved forces are those the next half
//! kick of the uninterrupted run uses.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "run/contact_module.hpp"
#include "run/simulation.hpp"
#include "comm/decomposition.hpp"

namespace polydem::app {

//! Version of the layout above; a file of another version is refused.
constexpr std::int64_t kCheckpointFormatVersion = 2;

//! Stage and servo state that the driver saves and reads back; polydem's checkpoint code only
//! stores it.
struct CheckpointExtras {
  std::map<std::string, double> numbers;
  std::map<std::string, std::string> strings;
};

//! The content of a checkpoint, in device Views as a run holds it.
struct Checkpoint {
  SimulationState state;
  neighbor::NeighborList list;                 //!< in the particle order of `state`
  physics::SlotVectorView tangential_history;  //!< parallel to list.neighbors
  neighbor::RebuildReference rebuild;
  double friction = 0.0;
  std::string neighbor_method;  //!< ContactSettings::method of the run
  int neighbor_levels = 0;      //!< size levels in use (the automatic choice, once made)
  double skin = 0.0;            //!< ContactSettings::skin (m)
  CheckpointExtras extras;
  int ranks = 1;                            //!< ranks of the run that wrote it
  std::array<int, 3> grid{{1, 1, 1}};       //!< its decomposition
  std::vector<std::int64_t> rank_counts;    //!< owned particles of each writer rank, in stored order
  std::vector<int> rank_levels;             //!< each writer rank's size-level count
  //! The tangential history as pair records by global ids (host; 3 values per record).
  std::vector<GlobalId> record_carrier, record_partner;
  std::vector<double> record_value;
  //! Whether the stored neighbor list continues the run as it is (one rank wrote it and one
  //! rank reads it); otherwise the lists are rebuilt from the records.
  bool has_list() const { return ranks == 1 && list.count > 0; }
};

//! The checkpoint of a running simulation (Views shared, not copied).
Checkpoint capture_checkpoint(const SimulationState& state, const ContactModule& contacts,
                              CheckpointExtras extras = {});

//! Writes `checkpoint` to `path` atomically (temporary file, fsync, rename). Throws
//! std::runtime_error naming the file on failure; an earlier file at `path` is then intact.
void write_checkpoint_file(const std::string& path, const Checkpoint& checkpoint);

//! Reads and validates a checkpoint. Throws std::runtime_error naming the file and the problem:
//! missing, not a readable HDF5 file (truncated, corrupt), another format version, a dataset or
//! attribute missing or of the wrong size, a content checksum mismatch, or (when
//! expected_particles >= 0) another particle count.
Checkpoint load_checkpoint(const std::string& path, std::int64_t expected_particles = -1);

//! Puts the contact state of a loaded checkpoint into `contacts` (a module made for the restart:
//! its method and skin must be the checkpoint's and, for "multi" with a stored list, its level
//! count checkpoint.neighbor_levels; otherwise throws, since the lists would differ). Sets
//! friction. Without a usable list (has_list() false) the records go in (restore_records).
void restore_contacts(const Checkpoint& checkpoint, ContactModule& contacts);

//! A restart on several ranks: rank 0 loads the file (`on_root`, ignored elsewhere) and every
//! rank gets its part: on the writer's rank count each rank its own stored run of particles, in
//! order; otherwise the particles of its subdomain. Records go with their carriers; scalars and
//! extras to all. Collective over dec.comm().
Checkpoint distribute_checkpoint(const Checkpoint* on_root, const comm::Decomposition& dec);

//! DIR/checkpoint_STEP.h5 files, the newest K of them kept, DIR/latest naming the newest.
class CheckpointWriter {
 public:
  //! keep >= 1. Collective over `comm`: every rank calls write(); rank 0 writes the file.
  CheckpointWriter(std::string directory, int keep = 3, MPI_Comm comm = MPI_COMM_WORLD);

  //! Writes the checkpoint of `state` now, updates DIR/latest, deletes older ones beyond `keep`.
  //! Returns the path written.
  std::string write(const SimulationState& state, const ContactModule& contacts,
                    const CheckpointExtras& extras = {});

  const std::string& directory() const { return directory_; }
  static std::string file_name(std::int64_t step);

 private:
  std::string directory_;
  int keep_;
  MPI_Comm comm_;
};

//! Writes a checkpoint every `interval_steps` steps, at the end of the step (the state a
//! restart continues from), with the driver's stage and servo state from `extras`.
class CheckpointOutput : public StepModule {
 public:
  using ExtrasSource = std::function<CheckpointExtras(const SimulationState&)>;
  CheckpointOutput(std::shared_ptr<CheckpointWriter> writer, std::int64_t interval_steps,
                   std::shared_ptr<ContactModule> contacts, ExtrasSource extras = {});
  std::string name() const override { return "checkpoint"; }
  void end_of_step(SimulationState& state) override;
  //! A checkpoint holds velocities and particle forces, no per-contact force.
  StepReads reads_of_step(const SimulationState& state) const override {
    return StepReads{false, (state.step + 1) % interval_ == 0};
  }

 private:
  std::shared_ptr<CheckpointWriter> writer_;
  std::int64_t interval_;
  std::shared_ptr<ContactModule> contacts_;
  ExtrasSource extras_;
};

//! The path DIR/latest names. Throws std::runtime_error when there is none.
std::string latest_checkpoint(const std::string& directory);

}  // namespace polydem::app
