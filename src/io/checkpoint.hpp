#pragma once
//! The checkpoint schema: what a checkpoint holds, in memory (Checkpoint) and in its one HDF5 file
//! (names, format version, checksum), and the write and read of that file. Putting a checkpoint
//! into a run is checkpoint_restore.hpp and checkpoint_distribute.hpp; the series of files a run
//! writes is checkpoint_writer.hpp.
//!
//! A checkpoint holds the particles in their current internal order (every per-particle array,
//! force and torque included, since the first half kick after a restart uses them), the box with
//! its strain rate, step, time and timestep, the contact module's neighbor list and its
//! tangential history (as records that name their slots), the rebuild criterion's reference state, friction,
//! the neighbor search's method, level count and skin, and an opaque block of named numbers and
//! strings for the driver's stage and servo state.
//!
//! Several ranks: rank 0 writes the one file, with every rank's owned particles rank by rank
//! (/particles/rank_counts says where each rank's run starts) and the tangential history as pair
//! records (/records: carrier id, partner id, value; see core/pair_records.hpp), and no global
//! neighbor list. Each rank's own contact state goes into /rank_local (format 3): its neighbor
//! list, its rebuild reference and its ghost send lists, so that a restart on the same
//! decomposition gets the same particles, ghosts and lists on every rank and continues bitwise
//! without a rebuild (a rebuild re-sorts the particles: another order of every sum). On another
//! decomposition the lists are rebuilt from the records. One-rank checkpoints keep the list
//! (bitwise restart without a rebuild) and carry the records too, so they restart on several
//! ranks as well.
//!
//! The tangential history is stored once, as the records (format 5). Each record also names its
//! slot in the list of the rank that wrote it (/records/slot: s where the slot's row particle is
//! the record's carrier, -1 - s where it is the partner) and /records/rank_counts says which
//! records each rank wrote, so a restart on the writer's decomposition puts every value back in
//! its slot exactly (the record is the slot's value times +-1). Formats 3 and 4 stored the history
//! a second time, per slot: 24 bytes a slot, 24 % of the file at N = 1e6 (perf/RESULTS.md, "Checkpoint
//! format 5").
//!
//! Layout (format_version 5; 4, with /neighbor/tangential_history parallel to the one-rank list,
//! the history in each /rank_local run and no /records/slot, rank_counts; 3, the same as 4 with
//! the content checksum over the records and rank runs last instead of first; and 2, also without
//! /rank_local, are read too): root attributes format_version, ranks, particles (count), step,
//! time, timestep, friction, box_lo, box_length, strain_rate, content_checksum; groups /particles
//! (id, position, velocity, angular_velocity, force, torque, radius, mass, inertia, level,
//! flags, rank_counts), /neighbor (offsets, neighbors, rank_levels; attributes method, levels,
//! skin, cutoff_skin), /records (carrier, partner, value, slot, rank_counts), /rebuild
//! (reference_position; attributes box_lo, box_length, strain_rate, skin, max_cutoff, builds),
//! /extras (number_keys, number_values, string_keys, string_values), /rank_local (sizes: two per
//! writer rank, the lengths of its runs in ints and reals; ints, reals: the runs rank by rank, in
//! the encoding of capture_rank_local in checkpoint.cpp).
#include <mpi.h>

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "run/contact_module.hpp"
#include "run/simulation.hpp"

namespace polydem::app {

//! Version of the layout above; a file of another version is refused. 4: the checksum visits the
//! records and rank runs first, the order in which the streaming writer sends them. 5: the
//! history only in the records, which name their slots.
constexpr std::int64_t kCheckpointFormatVersion = 5;
//! The oldest version still read (2: no /rank_local, a multi-rank one restarts with a rebuild).
constexpr std::int64_t kCheckpointOldestReadVersion = 2;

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
  //! Format 5: each record's slot in its writer rank's list (signed, see the layout above) and
  //! how many records each writer rank wrote, rank by rank (empty in older files).
  std::vector<int> record_slot;
  std::vector<std::int64_t> record_rank_counts;
  std::int64_t format_version = kCheckpointFormatVersion;  //!< of the file it was read from
  //! Several writer ranks: each one's contact state (list, rebuild reference, ghost send lists;
  //! the history too in formats 3 and 4) encoded as runs of ints and reals, rank by rank; `local_sizes` has the two run
  //! lengths of each rank. Empty in one-rank checkpoints and in those of format 2.
  std::vector<std::int64_t> local_sizes, local_ints;
  std::vector<double> local_reals;
  //! After distribution to the writer's decomposition: this rank's ghost send lists (with
  //! `list` and `rebuild` decoded from its run, `tangential_history` from its records or run).
  std::vector<std::vector<int>> ghost_send_lists;
  //! Whether the stored neighbor list continues the run as it is (one rank wrote it and one
  //! rank reads it, or each rank of the writer's decomposition reads its own); otherwise the
  //! lists are rebuilt from the records.
  bool has_list() const { return list_stored; }
  //! Set where `list` is filled: by the capture (a built list), from a one-rank file's list, or
  //! from this rank's own stored contact state, which may be an empty list (a rank that owned no
  //! particle): an empty list is a list, not a missing one.
  bool list_stored = false;
  //! Drops the arrays (particles, list, history, records, rank runs) once the run holds what it
  //! needs of them; the scalars (step, box, extras, settings) stay for the stages' set-up.
  void release_arrays() {
    state.particles = Particles();
    list = neighbor::NeighborList();
    tangential_history = physics::SlotVectorView();
    rebuild.position = VectorView();
    std::vector<GlobalId>().swap(record_carrier);
    std::vector<GlobalId>().swap(record_partner);
    std::vector<double>().swap(record_value);
    std::vector<int>().swap(record_slot);
    std::vector<std::int64_t>().swap(local_ints);
    std::vector<double>().swap(local_reals);
    std::vector<std::vector<int>>().swap(ghost_send_lists);
  }
};

//! The tangential history of `contacts` as pair records by global id (host; 3 values per record),
//! the form in which a checkpoint stores it.
void capture_history_records(const SimulationState& state, const ContactModule& contacts,
                             std::vector<GlobalId>& carrier, std::vector<GlobalId>& partner,
                             std::vector<double>& value);

//! This rank's contact state beyond its owned particles (neighbor list, rebuild reference, ghost
//! send lists), encoded for /rank_local.
void capture_rank_local(const ContactModule& contacts, std::vector<std::int64_t>& ints, std::vector<double>& reals);

//! The records one writer rank wrote, with their slots (format 5): where its history comes from.
struct RecordSlice {
  const int* slot = nullptr;
  const double* value = nullptr;  //!< 3 a record
  std::size_t count = 0;
};
//! The tangential history of a list of `slots` slots from its writer's records: the record's
//! value (times -1 where the slot's row is the partner) in each slot a record names, zero in the
//! others. Throws std::runtime_error when a record names a slot outside the list.
physics::SlotVectorView history_from_records(std::int64_t slots, const RecordSlice& records);

//! Decodes one rank's run of /rank_local into `c` (list, tangential_history, rebuild,
//! ghost_send_lists): the history from `records` (format 5), or from the run itself when
//! `records` is null (formats 3 and 4). Throws std::runtime_error when the run is inconsistent.
void adopt_rank_local(const std::int64_t* ints, std::size_t int_count, const double* reals, std::size_t real_count,
                      const RecordSlice* records, Checkpoint& c);

//! Writes the checkpoint of a running simulation to `path` atomically (temporary file, fsync,
//! rename). Collective over `comm` (MPI_COMM_NULL: this process alone): rank 0 writes the one
//! file. Every dataset is streamed from the Views of every rank, rank by rank, one block of rows
//! at a time (a rank sends its blocks to rank 0, which writes them and hashes them into the
//! content checksum): no rank holds a copy of the state or of another rank's arrays, only the
//! file image on rank 0 (h5::File) and one block. Throws std::runtime_error (WriteError when the
//! OS refused the write) naming the file on failure, on every rank with rank 0's message; an
//! earlier file at `path` is then intact.
void write_checkpoint_file(const std::string& path, const SimulationState& state, const ContactModule& contacts,
                           const CheckpointExtras& extras, MPI_Comm comm);
//! Rows per block of the streaming writer (default 32768); returns the previous value. For tests:
//! small blocks make every array cross block boundaries.
std::int64_t set_checkpoint_block_rows(std::int64_t rows);

//! Reads and validates a checkpoint. Throws std::runtime_error naming the file and the problem:
//! missing, not a readable HDF5 file (truncated, corrupt), another format version, a dataset or
//! attribute missing or of the wrong size, a content checksum mismatch, or (when
//! expected_particles >= 0) another particle count.
Checkpoint load_checkpoint(const std::string& path, std::int64_t expected_particles = -1);

}  // namespace polydem::app
