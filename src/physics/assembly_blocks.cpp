#include <algorithm>
#include <vector>

#include "physics/lane_pass.hpp"

namespace polydem::physics {

namespace {

//! The blocks assembly's partner: the share goes to j's sum at once when this block holds j's
//! first slot as a partner (then no earlier block adds to j), else the slot's force stays in
//! slot_force and the slot and its torque on j go to the block's list, for
//! ContactForces::compute_blocks to add after every block, in slot order. The list is the
//! block's own vector (one thread runs a block), a few per cent of its slots: no per-slot array.
struct BlockPartner {
  detail::Untracked<double* [6]> sums;
  detail::Untracked<const unsigned char*> direct;  //!< per slot: its block holds j's first slot
  detail::UntrackedSlots slot_force;
  std::vector<ListedShare>* listed;
  void release(int, int) const {}  // a slot out of contact adds nothing
  void operator()(int s, int j, const ContactLanes& l, int t) const {
    if (direct(s)) {
      for (int d = 0; d < 3; ++d) {
        sums(j, d) = sums(j, d) - l.force_on_i[d][t];
        sums(j, 3 + d) = sums(j, 3 + d) + l.torque_on_j[d][t];
      }
      return;
    }
    for (int d = 0; d < 3; ++d) slot_force(s, d) = l.force_on_i[d][t];
    listed->push_back(ListedShare{s, {l.torque_on_j[0][t], l.torque_on_j[1][t], l.torque_on_j[2][t]}});
  }
};

}  // namespace

// Host threads: blocks of rows with about equal slots, each through the serial lane pass; then
// the listed shares in slot order (block by block, each list in slot order), then the partner
// sums added to the particles. Every partner sum gets its shares in slot order starting from
// zero, as in the serial pass: the same bits, whatever the block count.
void ContactForces::compute_blocks(Particles& p, const PeriodicBox& box, double dt, bool advance_history,
                                   bool keep_slot_forces) {
  const int rows = list_.count;
  const auto partner = partner_sums(rows);
  const auto offsets = list_.offsets;
  const int pairs = list_.pairs();
  // Eight blocks per thread, taken dynamically, so that a thread on a slower core takes fewer:
  // this VM's two vCPUs were measured to differ by 1.5x for long stretches (perf/RESULTS.md,
  // 2026-12-18 session 9), and with two blocks per thread one thread spent a third of its time
  // waiting for the other (perf's samples, A20). More blocks list more shares, which one thread
  // adds after them: 8 per thread was the best of 2, 8, 16, 32 and 64 per thread on A1.2 and
  // A20 (shuffled, N = 96 000, two threads).
  const int blocks =
      rows == 0 ? 0 : block_count_ > 0 ? block_count_ : 8 * Kokkos::DefaultHostExecutionSpace().concurrency();
  // Kept between passes: nothing is allocated per step once the lists have grown to their size.
  std::vector<int>& first_row = block_first_row_;
  std::vector<std::vector<ListedShare>>& listed = block_listed_;
  first_row.assign(static_cast<std::size_t>(blocks) + 1, rows);
  listed.resize(static_cast<std::size_t>(blocks));
  for (auto& l : listed) l.clear();
  for (int b = 0; b < blocks; ++b) {  // the first row whose slots start at or after b / blocks of them
    const long long target = static_cast<long long>(pairs) * b / blocks;
    first_row[static_cast<std::size_t>(b)] =
        static_cast<int>(std::lower_bound(offsets.data(), offsets.data() + rows, target) - offsets.data());
  }
  // Which slots add to their partner at once is fixed by the list and the block boundaries:
  // found once per list (a slot-ordered byte each pass reads as it goes), not per slot and step
  // from j's first slot (a gather per slot and step).
  if (direct_share_.extent(0) != static_cast<std::size_t>(pairs) || direct_share_blocks_ != blocks) {
    direct_share_ = Kokkos::View<unsigned char*, MemSpace>(Kokkos::ViewAllocateWithoutInitializing("direct_share"), pairs);
    for (int b = 0; b < blocks; ++b) {
      const int begin = offsets(first_row[static_cast<std::size_t>(b)]),
                end = offsets(first_row[static_cast<std::size_t>(b) + 1]);
      for (int s = begin; s < end; ++s)
        // j's first slot as a partner (the reverse index is in slot order; s is one of them)
        direct_share_(s) = reverse_slots_(reverse_offsets_(list_.neighbors(s))) >= begin ? 1 : 0;
    }
    direct_share_blocks_ = blocks;
  }
  const HertzMindlinParams params = params_;
  const detail::LaneViews views(p, list_, slot_row_, history_, slot_force_);
  const detail::Untracked<double* [6]> sums(partner);
  const detail::Untracked<const unsigned char*> direct(direct_share_);
  const detail::UntrackedSlots slot_force(slot_force_);
  std::vector<ListedShare>* const block_lists = listed.data();
  const int* const block_row = first_row.data();
  Kokkos::parallel_for(
      "polydem::hertz_mindlin_blocks",
      Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace, Kokkos::Schedule<Kokkos::Dynamic>>(0, blocks),
      [=](const int k) {
        // Last block first: one thread then takes them in the order least like slot order, so a
        // share summed out of turn would change bits (and fail the assembly tests).
        const int b = blocks - 1 - k;
        ContactLanes lanes;  // 37 KB on this thread's stack
        const BlockPartner share{sums, direct, slot_force, block_lists + b};
        detail::lane_pass(params, views, box, dt, advance_history, keep_slot_forces, block_row[b], block_row[b + 1], lanes,
                  share);
      });
  // The listed shares: block 0 lists none (it holds the first slot of every partner it meets).
  const auto neighbors = list_.neighbors;
  listed_shares_ = 0;
  for (int b = 0; b < blocks; ++b) listed_shares_ += static_cast<long long>(listed[static_cast<std::size_t>(b)].size());
  for (int b = 1; b < blocks; ++b)
    for (const ListedShare& share : listed[static_cast<std::size_t>(b)]) {
      const int s = share.slot, j = neighbors(s);
      for (int d = 0; d < 3; ++d) {
        partner(j, d) = partner(j, d) - slot_force_(s, d);
        partner(j, 3 + d) = partner(j, 3 + d) + share.torque_on_j[d];
      }
    }
  slot_forces_kept_ = keep_slot_forces || !advance_history;
  detail::add_partner_sums(partner, p, rows);
}

}  // namespace polydem::physics
