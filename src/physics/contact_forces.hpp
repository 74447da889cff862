#pragma once
//! The loops that apply the Hertz–Mindlin law (hertz_mindlin.hpp) over a half neighbor list, and
//! the per-contact tangential history that lives parallel to the list's slots.
//!
//! Accumulation is deterministic and atomic-free: the pair kernel sums each row's forces on i in
//! registers and stores, per slot, what the pair does to j; a second kernel gathers those into j
//! through a transposed index (sorted, so the summation order is fixed). Same input, same thread
//! count, same trajectory, on every backend.
//!
//! With one host thread (a rank of an MPI-only run, or one core) a serial pass adds what each
//! pair does to j straight into a per-particle partner sum, in slot order: the same additions in
//! the same order as the gather, so the same bits, without the per-slot partner torque, the
//! transposed gather and the second sweep over the list (Assembly::serial; automatic picks it).
//!
//! On the host both run the contact law in vector loops (AVX2/AVX-512 with POLYDEM_HOST_ARCH):
//! a chunk of list slots at a time, the candidate test for every slot of the chunk, then the law
//! for its slots in contact, packed, in structure-of-arrays lanes, then the sums in slot order
//! (the lane pass). The device pass branches per pair instead; all paths do the same operations
//! per pair, so the same bits.
//!
//! Files: contact_forces.cpp (this interface: list adoption, path choice, scans and records), one
//! file per assembly path (assembly_gather.cpp, assembly_serial.cpp, assembly_lanes.cpp,
//! assembly_blocks.cpp), and the host paths' shared lane pass (lane_pass.hpp, lane_pass.cpp).
#include <memory>
#include <vector>

#include "core/box.hpp"
#include "core/pair_records.hpp"
#include "core/particles.hpp"
#include "neighbor/neighbor_list.hpp"
#include "physics/block_balance.hpp"
#include "physics/hertz_mindlin.hpp"

namespace polydem::physics {

//! Per-slot vectors component by component (LayoutLeft: each component contiguous over the
//! slots), so that the host pass loads and stores a chunk of them as whole vectors.
using SlotVectorView = Kokkos::View<double* [3], Kokkos::LayoutLeft, MemSpace>;

//! What a scan of the current contacts finds (for the safety check and thermo).
struct ContactCheck {
  int contacts = 0;                //!< pairs with δ > 0
  double max_overlap_ratio = 0.0;  //!< max δ / min(r_i, r_j)
  GlobalId worst_i = -1, worst_j = -1;
  bool finite = true;              //!< every position, velocity and force is finite
  GlobalId non_finite_id = -1;
};

//! The pairs in contact (δ > 0) of the current list with what each contact does, for output and
//! stress analysis. Contact k is between particle indices i(k) and j(k) (current order); the
//! forces are those on i (j gets minus them), split into the part along the normal n and the
//! rest: normal_force = (F·n) n, tangential_force = F − normal_force. branch = minimum image of
//! x_i − x_j (from j to i, along n), so Σ F ⊗ branch / V is the stress, compression positive.
//! Order: by row i, then by list slot, the same on every backend and thread count.
struct ContactRecords {
  int count = 0;
  Kokkos::View<int*, MemSpace> i, j;
  SlotVectorView normal_force, tangential_force, branch;
  Kokkos::View<double*, MemSpace> overlap;
};

//! Scratch of the host pass with one thread (lane_pass.hpp).
struct ContactLanes;

//! A share the blocks assembly adds after its blocks (its partner's first slot is in an earlier
//! block): the slot, whose force stays in slot_force, and the torque on the partner j.
struct ListedShare {
  int slot;
  double torque_on_j[3];
};

//! How the pass runs and how the partner's share of each pair reaches it (see above):
//! gather: the device pass, one row per thread, then the transposed gather (every backend);
//! lanes: host threads, blocks of rows through the vectorised lane pass, then the same gather;
//! serial: one host thread, the lane pass with the partner's share summed at once;
//! blocks: host threads, contiguous blocks of rows through the serial pass; a partner's share is
//! summed at once by the block that holds the partner's first slot (no earlier block adds to
//! it), and the few others are listed and added after every block, in slot order.
//! All four give the same bits.
enum class Assembly { automatic, gather, serial, lanes, blocks };

class ContactForces {
 public:
  explicit ContactForces(const HertzMindlinParams& params) : params_(params) {}

  //! automatic: with host memory, serial for one thread and blocks for more (on two threads ~30 %
  //! faster than lanes, whose per-slot stores and gather cost more than the listed shares);
  //! gather on a device.
  void set_assembly(Assembly assembly) { assembly_ = assembly; }
  //! The path compute() takes now.
  Assembly assembly_in_use() const;
  //! Blocks assembly: the number of row blocks. 0 (the default): one block per host thread, each
  //! thread running its own block, with the blocks' sizes moved to the speeds the threads were
  //! measured to run at (block_balance.hpp). A count > 0: that many blocks of equal slots, taken
  //! dynamically by the threads. Any count and any sizes give the same bits; more blocks list
  //! more shares, which one thread adds after them.
  void set_block_count(int blocks) { block_count_ = blocks; }
  //! Blocks assembly, default count: the blocks' shares of the slots (one per host thread; they
  //! sum to 1), as the balance left them or as set_block_shares() set them.
  const std::vector<double>& block_shares() const { return block_share_; }
  //! Starts the default count's blocks at these shares (positive; normalised to sum 1), one block
  //! per share from then on (whatever the thread count: the static split gives each thread a run
  //! of blocks); the balance moves them from there.
  void set_block_shares(const std::vector<double>& shares);
  //! Blocks assembly: shares of the last pass listed and added after the blocks.
  long long listed_shares() const { return listed_shares_; }

  const HertzMindlinParams& params() const { return params_; }
  void set_friction(double friction) { params_.friction = friction; }

  //! Take a freshly built list. Each pair that was in the previous list keeps its tangential
  //! history exactly (sign-flipped when its (i, j) order flipped); `order` maps new particle
  //! indices to the indices the previous list was built on (empty View: unchanged order).
  void adopt_list(const neighbor::NeighborList& list, const Kokkos::View<int*, MemSpace>& order);

  //! The tangential history of the current list (non-zero entries only) as records attached to
  //! each pair's carrier, by the particles' current indices: what survives a reorder of the
  //! particles (reorder_carriers) and a migration to other ranks (comm::GhostExchange::migrate).
  //! With `slots`: also each record's slot in this list, as s where the slot's row particle is the
  //! carrier and -1 - s where it is the partner (the checkpoint's /records/slot).
  PairRecords history_records(const Particles& particles, IntView* slots = nullptr) const;
  //! Take a freshly built list over `particles` (owned and ghosts); every pair with a record
  //! keeps its tangential history exactly (found by its carrier and the partner's global id).
  void adopt_list(const neighbor::NeighborList& list, const Particles& particles, const PairRecords& records);

  //! Adds contact forces and torques to the particles; advances the tangential history by dt
  //! unless this is the set-up pass before a run. `keep_slot_forces` false: nothing will read
  //! slot_force() of this pass, so a path that does not need it for its assembly (serial) does
  //! not store it (one store stream per slot fewer); slot_forces_kept() says so until the next.
  void compute(Particles& particles, const PeriodicBox& box, double dt, bool advance_history,
               bool keep_slot_forces = true);

  ContactCheck check(const Particles& particles, const PeriodicBox& box) const;
  //! Contacts (δ > 0) per particle.
  //! Contacts (δ > 0) per particle, owned and ghosts (a ghost's count is what this rank's pairs
  //! add to its owner: the ghost exchange's reverse sum completes the owner's count).
  Kokkos::View<int*, MemSpace> contact_counts(const Particles& particles, const PeriodicBox& box) const;

  //! The contacts now, with forces from the current positions, velocities and tangential history
  //! as the set-up force pass sees them (history not advanced, nothing modified). After a step
  //! the damping part differs at O(dt) from the particles' stored force, which velocity Verlet
  //! computed from the velocities before the final half kick.
  ContactRecords contact_records(const Particles& particles, const PeriodicBox& box) const;

  //! Take a list together with its tangential history exactly as saved (restart from a
  //! checkpoint): no history transfer from the list held before.
  void restore(const neighbor::NeighborList& list, const SlotVectorView& history);

  const neighbor::NeighborList& list() const { return list_; }
  //! Elastic tangential displacement of i relative to j, per list slot.
  const SlotVectorView& tangential_history() const { return history_; }
  SlotVectorView& tangential_history() { return history_; }
  //! Force on i of each slot's pair from the last compute() (zero where not in contact), if
  //! slot_forces_kept().
  const SlotVectorView& slot_force() const { return slot_force_; }
  //! Whether slot_force() holds the last pass's forces (false after a pass told not to keep them).
  bool slot_forces_kept() const { return slot_forces_kept_; }

  //! Holds `list` with `history` parallel to its slots and builds the transposed index. Public
  //! only because nvcc refuses extended device lambdas in private member functions.
  void install_list(const neighbor::NeighborList& list, const SlotVectorView& history);
  //! Adds each slot's partner share (−slot force, slot torque on j) to its partner j through the
  //! transposed index, in slot order. Public for the same reason.
  void gather_partner_shares(Particles& particles);
  //! The gather assembly (assembly_gather.cpp): the device pass, one row per thread, each slot's
  //! partner share stored, then gather_partner_shares(). Public for the same reason.
  void compute_gather(Particles& particles, const PeriodicBox& box, double dt, bool advance_history);

 private:
  void compute_serial(Particles& particles, const PeriodicBox& box, double dt, bool advance_history,
                      bool keep_slot_forces);
  void compute_blocks(Particles& particles, const PeriodicBox& box, double dt, bool advance_history,
                      bool keep_slot_forces);
  void compute_lanes(Particles& particles, const PeriodicBox& box, double dt, bool advance_history);
  //! The host passes' partner sums, grown to `rows` if needed.
  const Kokkos::View<double* [6], MemSpace>& partner_sums(int rows);
  HertzMindlinParams params_;
  neighbor::NeighborList list_;
  SlotVectorView history_;
  SlotVectorView slot_force_;     //!< force on i of the slot's pair (the partner j gets minus it)
  SlotVectorView slot_torque_j_;  //!< torque on the partner j (gather assembly)
  bool slot_forces_kept_ = true;
  int block_count_ = 0;
  long long listed_shares_ = 0;
  Assembly assembly_ = Assembly::automatic;
  Kokkos::View<double* [6], MemSpace> partner_sums_;  //!< serial assembly: force and torque on each j
  std::shared_ptr<ContactLanes> lanes_;                //!< serial assembly: scratch (copies share it)
  Kokkos::View<int*, MemSpace> reverse_offsets_, reverse_slots_;  //!< slots where a particle is j
  Kokkos::View<int*, MemSpace> slot_row_;                          //!< the row i of each slot
  Kokkos::View<unsigned char*, MemSpace> direct_share_;  //!< blocks assembly: 1 where the share goes to j at once
  std::vector<int> direct_share_rows_;                   //!< the block boundaries direct_share_ was made for
  std::vector<int> block_first_row_;                    //!< per block: its first row
  std::vector<double> block_share_;                     //!< default count: each block's share of the slots
  BlockTimes block_times_;                              //!< default count: the balance's window
  int balanced_blocks_ = 0;                             //!< default count: blocks (0: one per host thread)
  std::vector<double> block_seconds_;                   //!< default count: each block's time in the last pass
  std::vector<std::vector<ListedShare>> block_listed_;  //!< per block: the shares it listed, in slot order
};

}  // namespace polydem::physics
