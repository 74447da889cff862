#include "physics/contact_forces.hpp"

#include "physics/contact_kinematics.hpp"

namespace polydem::physics {

using IndexView = Kokkos::View<int*, MemSpace>;

// The device pass (any backend): one row per thread, the partner's share stored per slot, then
// the gather.
void ContactForces::compute_gather(Particles& p, const PeriodicBox& box, double dt, bool advance_history) {
  const HertzMindlinParams params = params_;
  const IndexView offsets = list_.offsets, neighbors = list_.neighbors;
  const SlotVectorView history = history_, slot_force = slot_force_, slot_torque_j = slot_torque_j_;
  const Particles particles = p;
  const VectorView force = p.force, torque = p.torque;

  Kokkos::parallel_for(
      "polydem::hertz_mindlin_pairs", Kokkos::RangePolicy<ExecSpace>(0, list_.count), KOKKOS_LAMBDA(const int i) {
        Vec3 force_i{{0.0, 0.0, 0.0}}, torque_i{{0.0, 0.0, 0.0}};
        const MinimumImage image(box);
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const int j = neighbors(s);
          ContactKinematics c;
          if (!detail::contact_kinematics(particles, box, image, i, j, c)) {
            for (int d = 0; d < 3; ++d) {
              if (advance_history) history(s, d) = 0.0;  // contact lost: the spring is released
              slot_force(s, d) = 0.0;
              slot_torque_j(s, d) = 0.0;
            }
            continue;
          }
          Vec3 displacement = load3(history, s);
          const ContactResult r = hertz_mindlin(params, c, displacement, dt, advance_history);
          if (advance_history) store3(history, s, displacement);
          store3(slot_force, s, r.force_on_i);
          store3(slot_torque_j, s, r.torque_on_j);
          force_i = force_i + r.force_on_i;
          torque_i = torque_i + r.torque_on_i;
        }
        for (int d = 0; d < 3; ++d) {
          force(i, d) += force_i[d];
          torque(i, d) += torque_i[d];
        }
      });

  gather_partner_shares(p);
}

void ContactForces::gather_partner_shares(Particles& p) {
  const VectorView force = p.force, torque = p.torque;
  const SlotVectorView slot_force = slot_force_, slot_torque_j = slot_torque_j_;
  const IndexView reverse_offsets = reverse_offsets_, reverse_slots = reverse_slots_;
  Kokkos::parallel_for(
      "polydem::gather_partner_forces", Kokkos::RangePolicy<ExecSpace>(0, list_.count),
      KOKKOS_LAMBDA(const int j) {
        Vec3 f{{0.0, 0.0, 0.0}}, t{{0.0, 0.0, 0.0}};
        for (int a = reverse_offsets(j); a < reverse_offsets(j + 1); ++a) {
          const int s = reverse_slots(a);
          f = f - load3(slot_force, s);
          t = t + load3(slot_torque_j, s);
        }
        for (int d = 0; d < 3; ++d) {
          force(j, d) += f[d];
          torque(j, d) += t[d];
        }
      });
}

}  // namespace polydem::physics
