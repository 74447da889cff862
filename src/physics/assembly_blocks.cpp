#include <algorithm>
#include <chrono>
#include <stdexcept>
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

void ContactForces::set_block_shares(const std::vector<double>& shares) {
  double sum = 0.0;
  for (const double s : shares) {
    if (!(s > 0.0)) throw std::invalid_argument("ContactForces::set_block_shares: every share must be positive");
    sum += s;
  }
  block_share_ = shares;
  for (double& s : block_share_) s /= sum;
  balanced_blocks_ = static_cast<int>(shares.size());
  block_times_.reset(block_share_.size());
}

// Host threads: blocks of rows with the slots their shares give, each through the serial lane
// pass; then the listed shares in slot order (block by block, each list in slot order), then the
// partner sums added to the particles. Every partner sum gets its shares in slot order starting
// from zero, as in the serial pass: the same bits, whatever the block count and boundaries.
void ContactForces::compute_blocks(Particles& p, const PeriodicBox& box, double dt, bool advance_history,
                                   bool keep_slot_forces) {
  const int rows = list_.count;
  const auto partner = partner_sums(rows);
  const auto offsets = list_.offsets;
  const int pairs = list_.pairs();
  // The default: one block per thread, each thread its own block every pass (a static split),
  // sized by the balance. One block per thread lists the fewest shares: on the 2-core VM (A20
  // shuffled, N = 96 000, equal vCPUs) 2 blocks ran 10-15 % faster than 16 and, at N = 8 000,
  // twice as fast (perf/RESULTS.md, 2026-12-18 session 10). An explicit count: equal blocks
  // taken dynamically, last block first.
  const int threads = Kokkos::DefaultHostExecutionSpace().concurrency();
  const bool balanced = block_count_ <= 0;
  const int balanced_blocks = balanced_blocks_ > 0 ? balanced_blocks_ : threads;
  if (balanced && static_cast<int>(block_share_.size()) != balanced_blocks)
    set_block_shares(std::vector<double>(static_cast<std::size_t>(balanced_blocks), 1.0));
  const int blocks = rows == 0 ? 0 : balanced ? balanced_blocks : block_count_;
  // Kept between passes: nothing is allocated per step once the lists have grown to their size.
  std::vector<int>& first_row = block_first_row_;
  std::vector<std::vector<ListedShare>>& listed = block_listed_;
  first_row.assign(static_cast<std::size_t>(blocks) + 1, rows);
  listed.resize(static_cast<std::size_t>(blocks));
  for (auto& l : listed) l.clear();
  double start_fraction = 0.0;
  for (int b = 0; b < blocks; ++b) {  // the first row whose slots start at or after the block's share
    const long long target = balanced ? static_cast<long long>(start_fraction * pairs + 0.5)
                                      : static_cast<long long>(pairs) * b / blocks;
    if (balanced) start_fraction += block_share_[static_cast<std::size_t>(b)];
    first_row[static_cast<std::size_t>(b)] =
        b == 0 ? 0
               : static_cast<int>(std::lower_bound(offsets.data(), offsets.data() + rows, target) - offsets.data());
  }
  // Which slots add to their partner at once is fixed by the list and the block boundaries:
  // found when either changes (a slot-ordered byte each pass reads as it goes), not per slot and
  // step from j's first slot (a gather per slot and step).
  if (direct_share_.extent(0) != static_cast<std::size_t>(pairs) || direct_share_rows_ != first_row) {
    if (direct_share_.extent(0) != static_cast<std::size_t>(pairs))
      direct_share_ =
          Kokkos::View<unsigned char*, MemSpace>(Kokkos::ViewAllocateWithoutInitializing("direct_share"), pairs);
    const auto direct = direct_share_;
    const auto reverse_offsets = reverse_offsets_, reverse_slots = reverse_slots_, neighbors = list_.neighbors;
    const int* const block_row = first_row.data();
    Kokkos::parallel_for(
        "polydem::blocks_direct_shares", Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace>(0, blocks),
        [=](const int b) {
          const int begin = offsets(block_row[b]), end = offsets(block_row[b + 1]);
          for (int s = begin; s < end; ++s)
            // j's first slot as a partner (the reverse index is in slot order; s is one of them)
            direct(s) = reverse_slots(reverse_offsets(neighbors(s))) >= begin ? 1 : 0;
        });
    direct_share_rows_ = first_row;
  }
  const HertzMindlinParams params = params_;
  const detail::LaneViews views(p, list_, slot_row_, history_, slot_force_);
  const detail::Untracked<double* [6]> sums(partner);
  const detail::Untracked<const unsigned char*> direct(direct_share_);
  const detail::UntrackedSlots slot_force(slot_force_);
  std::vector<ListedShare>* const block_lists = listed.data();
  const int* const block_row = first_row.data();
  const auto run_block = [=](const int b) {
    ContactLanes lanes;  // 37 KB on this thread's stack
    const BlockPartner share{sums, direct, slot_force, block_lists + b};
    detail::lane_pass(params, views, box, dt, advance_history, keep_slot_forces, block_row[b], block_row[b + 1], lanes,
                      share);
  };
  if (balanced) {
    block_seconds_.assign(static_cast<std::size_t>(blocks), 0.0);
    double* const seconds = block_seconds_.data();
    Kokkos::parallel_for(
        "polydem::hertz_mindlin_blocks_balanced",
        Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace, Kokkos::Schedule<Kokkos::Static>>(0, blocks),
        [=](const int b) {
          const auto start = std::chrono::steady_clock::now();
          run_block(b);
          seconds[b] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        });
  } else {
    Kokkos::parallel_for(
        "polydem::hertz_mindlin_blocks",
        Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace, Kokkos::Schedule<Kokkos::Dynamic>>(0, blocks),
        // Last block first: one thread then takes them in the order least like slot order, so a
        // share summed out of turn would change bits (and fail the assembly tests).
        [=](const int k) { run_block(blocks - 1 - k); });
  }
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
  if (balanced && blocks > 1) {
    // The balance: every kBalanceWindow passes, move the boundaries if the measured speeds say
    // the slowest block takes more than kBalanceTolerance longer than a balanced split would.
    constexpr int kBalanceWindow = 20;
    constexpr double kBalanceTolerance = 0.03;
    for (int b = 0; b < blocks; ++b) {
      const auto k = static_cast<std::size_t>(b);
      block_times_.slots[k] += offsets(first_row[k + 1]) - offsets(first_row[k]);
      block_times_.seconds[k] += block_seconds_[k];
    }
    if (++block_times_.passes == kBalanceWindow) {
      bool changed = false;
      block_share_ = balanced_block_shares(block_share_, block_times_, kBalanceTolerance, changed);
      block_times_.reset(block_share_.size());
    }
  }
}

}  // namespace polydem::physics
