#pragma once
//! The checkpoints a run writes: DIR/checkpoint_STEP.h5 (STEP zero-padded), each written under a
//! temporary name, flushed, fsync'ed and renamed; then DIR/latest (one line: the newest file's
//! name) is replaced atomically; then all but the newest `keep` checkpoints are deleted. A write
//! killed at any point leaves `latest` naming a complete checkpoint.
//!
//! Several ranks: rank 0 writes the one file, every rank's owned particles rank by rank in its
//! order and its contact state, streamed to it block by block (checkpoint.hpp); each rank's lists
//! go into its /rank_local run, so that a restart on the same decomposition continues bitwise
//! without a rebuild.
#include <mpi.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "io/checkpoint.hpp"

namespace polydem::app {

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

//! The checkpoint files of `directory` other than `except` that load without error, newest
//! first (what a restart can take when the newest is damaged). Reads each one whole.
std::vector<std::string> intact_checkpoints(const std::string& directory, const std::string& except);

//! For the message refusing the damaged checkpoint `damaged`: the intact ones beside it and how to
//! restart from one ("; intact older checkpoints: A, B; restart from one with --restart A"), or
//! that there is none.
std::string restart_alternatives(const std::string& damaged);

}  // namespace polydem::app
