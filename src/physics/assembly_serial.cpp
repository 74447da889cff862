#include <memory>

#include "physics/lane_pass.hpp"

namespace polydem::physics {

namespace {

//! What the host lane pass does with the partner's share of a contact (slot s, partner j, lane
//! output t): add it to j's partner sum at once (one thread), or store it per slot for the gather
//! (and +0 for the chunk's slots out of contact, as the device pass stores).
struct PartnerSums {
  detail::Untracked<double* [6]> sums;
  void release(int, int) const {}  // a slot out of contact adds nothing
  void operator()(int, int j, const ContactLanes& l, int t) const {
    for (int d = 0; d < 3; ++d) {
      sums(j, d) = sums(j, d) - l.force_on_i[d][t];
      sums(j, 3 + d) = sums(j, 3 + d) + l.torque_on_j[d][t];
    }
  }
};

}  // namespace

// One thread: one lane pass over all rows with the partner's share summed at once, then the
// partner sums added to the particles (the gather's order, so the same bits).
void ContactForces::compute_serial(Particles& p, const PeriodicBox& box, double dt, bool advance_history,
                                   bool keep_slot_forces) {
  const int rows = list_.count;
  const auto partner = partner_sums(rows);
  if (!lanes_) lanes_ = std::make_shared<ContactLanes>();
  detail::lane_pass(params_, detail::LaneViews(p, list_, slot_row_, history_, slot_force_), box, dt,
                    advance_history, keep_slot_forces, 0, rows, *lanes_, PartnerSums{partner});
  slot_forces_kept_ = keep_slot_forces || !advance_history;
  detail::add_partner_sums(partner, p, rows);
}

}  // namespace polydem::physics
