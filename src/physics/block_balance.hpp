#pragma once
//! Thread balance of the blocks assembly (assembly_blocks.cpp): one block of rows per host
//! thread, each block's share of the list's slots set from the speed its thread was measured to
//! run at. Plain host arithmetic over per-block numbers; it knows nothing of contacts.
//!
//! Why: a block per thread lists the fewest partner shares (those are added by one thread after
//! the blocks), but an even split runs at the pace of the slowest core. The 2-core VM of
//! perf/RESULTS.md had its two vCPUs 1.0x to 1.5x apart, changing over minutes; a fixed split
//! cannot fit both. The blocks assembly gives the same bits for any block boundaries, so moving
//! them by measured time keeps every result bitwise.
#include <cstddef>
#include <vector>

namespace polydem::physics {

//! Measured over a window of passes, per block: slots done and seconds taken.
struct BlockTimes {
  std::vector<double> slots, seconds;
  int passes = 0;
  void reset(std::size_t blocks) {
    slots.assign(blocks, 0.0);
    seconds.assign(blocks, 0.0);
    passes = 0;
  }
};

//! The shares (fractions of the slots, summing to 1) that would make every block take the same
//! time, if each block's thread keeps the speed it had, s_b = slots_b / seconds_b: share_b =
//! s_b / Σ s. Returns `share` unchanged, and `changed` false, when the window has a block with no
//! slots or no time, or when the current shares are predicted to be within `tolerance` of the
//! balanced time: max_b share_b / s_b against 1 / Σ s (the hysteresis that keeps timing noise
//! from moving the boundaries every window). Each new share is at least `floor` / blocks.
inline std::vector<double> balanced_block_shares(const std::vector<double>& share, const BlockTimes& times,
                                                 double tolerance, bool& changed, double floor = 0.1) {
  changed = false;
  const std::size_t blocks = share.size();
  if (blocks < 2 || times.slots.size() != blocks || times.seconds.size() != blocks) return share;
  std::vector<double> speed(blocks);
  double total_speed = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) {
    if (!(times.slots[b] > 0.0) || !(times.seconds[b] > 0.0)) return share;
    speed[b] = times.slots[b] / times.seconds[b];
    total_speed += speed[b];
  }
  double predicted = 0.0;  // the slowest block's time, per slot of the whole list
  for (std::size_t b = 0; b < blocks; ++b) predicted = predicted > share[b] / speed[b] ? predicted : share[b] / speed[b];
  const double balanced = 1.0 / total_speed;
  if (predicted <= (1.0 + tolerance) * balanced) return share;
  std::vector<double> next(blocks);
  double sum = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) {
    const double lowest = floor / static_cast<double>(blocks);
    next[b] = speed[b] / total_speed > lowest ? speed[b] / total_speed : lowest;
    sum += next[b];
  }
  for (double& s : next) s /= sum;
  changed = true;
  return next;
}

}  // namespace polydem::physics
