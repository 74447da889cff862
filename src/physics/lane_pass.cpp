#include "physics/lane_pass.hpp"

namespace polydem::physics::detail {

namespace {

//! The candidate test and the contact law for slots [first, first + count): the operations of
//! contact_kinematics() and hertz_mindlin(), pair by pair, so the same bits as the device pass's
//! row loop. (1) The test, one vector loop over the slots (lane m = slot first + m); (2) the
//! slots in contact packed, in slot order; (3) the law, one vector loop over them (no lane
//! spent on a slot out of contact: in a list with a skin many are, 2 % to 57 % in the
//! step_bench packings; and two shorter loops spill fewer registers than one: the packed pass
//! was 5 to 16 % faster than one loop over every slot, even at 98 % in contact), its outputs in
//! contact order; (4) one vector loop over the slots again: history and slot force stored from
//! those outputs, +0 for the slots out of contact (the spring released), as the device pass writes.
//! Returns the number of contacts; lane output t is that of slot first + l.contact_slot[t].
//! Without `keep_slot_forces` the slot forces are not stored (the caller sums the lane outputs).
template <TangentialUpdate update, bool advance_history, bool keep_slot_forces>
int contact_law_on_lanes(const HertzMindlinParams& params, const LaneViews& v, const PeriodicBox& box,
                         const MinimumImage& image, double dt, int first, int count, ContactLanes& l) {
  const auto position = v.position, velocity = v.velocity, spin = v.spin;
  const auto radius = v.radius, mass = v.mass;
  const auto neighbors = v.neighbors, slot_row = v.slot_row;
  const auto history = v.history, slot_force = v.slot_force;
#pragma GCC ivdep
  for (int m = 0; m < count; ++m) {
    const int i = slot_row(first + m), j = neighbors(first + m);
    const Vec3 branch = image(load3(position, i) - load3(position, j));
    const double distance2 = norm2(branch);
    const double radius_sum = radius(i) + radius(j);
    l.touching[m] = distance2 < radius_sum * radius_sum;
    l.branch[0][m] = branch[0];
    l.branch[1][m] = branch[1];
    l.branch[2][m] = branch[2];
    l.distance2[m] = distance2;
  }
  int contacts = 0;
  for (int m = 0; m < count; ++m) {  // packing without a branch
    l.contact_slot[contacts] = m;
    l.contact_rank[m] = contacts;
    contacts += l.touching[m];
  }
#pragma GCC ivdep
  for (int t = 0; t < contacts; ++t) {
    const int m = l.contact_slot[t], s = first + m, i = slot_row(s), j = neighbors(s);
    const Vec3 branch{{l.branch[0][m], l.branch[1][m], l.branch[2][m]}};
    const double radius_sum = radius(i) + radius(j);
    ContactKinematics c;
    c.distance = math::sqrt(l.distance2[m]);
    c.normal = (1.0 / c.distance) * branch;
    c.overlap = radius_sum - c.distance;
    c.radius_i = radius(i);
    c.radius_j = radius(j);
    c.effective_radius = c.radius_i * c.radius_j / radius_sum;
    c.effective_mass = mass(i) * mass(j) / (mass(i) + mass(j));
    c.relative_velocity = load3(velocity, i) - load3(velocity, j) + box.affine_velocity(branch);
    c.angular_velocity_i = load3(spin, i);
    c.angular_velocity_j = load3(spin, j);
    Vec3 displacement = load3(history, s);
    const ContactResult r = hertz_mindlin_with<update>(params, c, displacement, dt, advance_history);
    if (advance_history) {
      l.history[0][t] = displacement[0];
      l.history[1][t] = displacement[1];
      l.history[2][t] = displacement[2];
    }
    l.force_on_i[0][t] = r.force_on_i[0];
    l.force_on_i[1][t] = r.force_on_i[1];
    l.force_on_i[2][t] = r.force_on_i[2];
    l.torque_on_i[0][t] = r.torque_on_i[0];
    l.torque_on_i[1][t] = r.torque_on_i[1];
    l.torque_on_i[2][t] = r.torque_on_i[2];
    l.torque_on_j[0][t] = r.torque_on_j[0];
    l.torque_on_j[1][t] = r.torque_on_j[1];
    l.torque_on_j[2][t] = r.torque_on_j[2];
  }
#pragma GCC ivdep
  for (int m = 0; m < count; ++m) {  // by slot: the new histories; out of contact, springs released
    const bool touching = l.touching[m];
    const int t = l.contact_rank[m];
    for (int d = 0; d < 3; ++d) {
      if (advance_history) history(first + m, d) = touching ? l.history[d][t] : 0.0;
      if (keep_slot_forces) slot_force(first + m, d) = touching ? l.force_on_i[d][t] : 0.0;
    }
  }
  return contacts;
}

}  // namespace

// contact_law_on_lanes with its compile-time switches picked once per chunk.
template <TangentialUpdate update>
int law_on_lanes(const HertzMindlinParams& params, const LaneViews& v, const PeriodicBox& box, const MinimumImage& image,
                 double dt, bool advance_history, bool keep_slot_forces, int first, int count, ContactLanes& l) {
  if (!advance_history) return contact_law_on_lanes<update, false, true>(params, v, box, image, dt, first, count, l);
  return keep_slot_forces ? contact_law_on_lanes<update, true, true>(params, v, box, image, dt, first, count, l)
                          : contact_law_on_lanes<update, true, false>(params, v, box, image, dt, first, count, l);
}

template int law_on_lanes<TangentialUpdate::lammps2021>(const HertzMindlinParams&, const LaneViews&, const PeriodicBox&,
                                                        const MinimumImage&, double, bool, bool, int, int,
                                                        ContactLanes&);
template int law_on_lanes<TangentialUpdate::time_consistent>(const HertzMindlinParams&, const LaneViews&,
                                                             const PeriodicBox&, const MinimumImage&, double, bool,
                                                             bool, int, int, ContactLanes&);

//! The host passes' last sweep: each partner sum added to its particle and cleared (so that the
//! sums are all zero between passes; they are allocated so).
void add_partner_sums(const Kokkos::View<double* [6], MemSpace>& partner, Particles& p, int rows) {
  const VectorView force = p.force, torque = p.torque;
  Kokkos::parallel_for(
      "polydem::add_partner_sums", Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace>(0, rows),
      [=](const int j) {
        for (int d = 0; d < 3; ++d) {
          force(j, d) += partner(j, d);
          torque(j, d) += partner(j, 3 + d);
          partner(j, d) = 0.0;
          partner(j, 3 + d) = 0.0;
        }
      });
}

}  // namespace polydem::physics::detail

namespace polydem::physics {

// All zero between passes: allocated so, and add_partner_sums() clears what it adds.
const Kokkos::View<double* [6], MemSpace>& ContactForces::partner_sums(int rows) {
  if (static_cast<int>(partner_sums_.extent(0)) < rows)
    partner_sums_ = Kokkos::View<double* [6], MemSpace>("partner_sums", rows);
  return partner_sums_;
}

}  // namespace polydem::physics
