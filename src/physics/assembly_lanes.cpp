#include "physics/lane_pass.hpp"

namespace polydem::physics {

namespace {

struct SlotTorques {
  detail::UntrackedSlots torque_on_j;
  void release(int first, int count) const {  // every slot of the chunk; contacts overwrite theirs
    for (int d = 0; d < 3; ++d)
      for (int s = first; s < first + count; ++s) torque_on_j(s, d) = 0.0;
  }
  void operator()(int s, int, const ContactLanes& l, int t) const {
    for (int d = 0; d < 3; ++d) torque_on_j(s, d) = l.torque_on_j[d][t];
  }
};

}  // namespace

// Host threads: lane passes over blocks of rows, the partner's share stored per slot, then the
// gather.
void ContactForces::compute_lanes(Particles& p, const PeriodicBox& box, double dt, bool advance_history) {
  constexpr int kRowsPerBlock = 64;
  const int rows = list_.count;
  const int blocks = (rows + kRowsPerBlock - 1) / kRowsPerBlock;
  const HertzMindlinParams params = params_;
  const detail::LaneViews views(p, list_, slot_row_, history_, slot_force_);
  const SlotTorques partner{slot_torque_j_};
  Kokkos::parallel_for(
      "polydem::hertz_mindlin_lanes", Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace>(0, blocks),
      [=](const int b) {
        ContactLanes lanes;  // 37 KB on this thread's stack
        const int row_end = (b + 1) * kRowsPerBlock < rows ? (b + 1) * kRowsPerBlock : rows;
        detail::lane_pass(params, views, box, dt, advance_history, true, b * kRowsPerBlock, row_end, lanes, partner);
      });
  gather_partner_shares(p);
}

}  // namespace polydem::physics
