#pragma once
//! Internal to the host assembly paths (assembly_serial.cpp, assembly_lanes.cpp,
//! assembly_blocks.cpp): the lane pass, which runs the contact law over a chunk of list slots at a
//! time in structure-of-arrays lanes (vector loops), then sums in slot order and hands each
//! contact's partner share to the path's Partner. Includes only what contact_forces.hpp includes.
#include "physics/contact_forces.hpp"

namespace polydem::physics {

//! The host pass's scratch: one lane per list slot of a chunk of the list, structure of arrays,
//! so that the candidate test and the contact law run as vector loops over the chunk.
struct ContactLanes {
  static constexpr int kSlots = 256;  //!< list slots per chunk (the lanes stay in L1 and L2)
  // Each array one cache line longer than the chunk: arrays 2 KiB apart would all map to the
  // same L1 sets, and the lane loop touches all of them at the same index.
  static constexpr int kStride = kSlots + 8;
  //! out, contact t of the chunk (in slot order): what its pair does, and its new tangential
  //! history. Stored in contact order, not by slot: contiguous vector stores instead of
  //! scatters (a vector scatter costs about twice the micro-operations of a gather).
  double force_on_i[3][kStride], torque_on_i[3][kStride], torque_on_j[3][kStride];
  double history[3][kStride];
  int touching[kStride];                        //!< the candidate test: δ > 0
  double branch[3][kStride], distance2[kStride];  //!< its minimum image x_i − x_j, squared norm
  int contact_slot[kStride];                    //!< the slots in contact (lane m), packed
  int contact_rank[kStride];                    //!< lane m's contact t, if it is one
};

namespace detail {

using IndexView = Kokkos::View<int*, MemSpace>;

//! What the lane pass reads and writes, as views that keep no reference count: built once per
//! pass, they are copied per chunk for free (a counted view copy is an atomic increment and
//! decrement, ~1 % of a step when made per chunk).
template <class T, class Layout = typename VectorView::array_layout>
using Untracked = Kokkos::View<T, Layout, MemSpace, Kokkos::MemoryTraits<Kokkos::Unmanaged>>;
using UntrackedSlots = Untracked<double* [3], SlotVectorView::array_layout>;
struct LaneViews {
  Untracked<const double* [3]> position, velocity, spin;
  Untracked<const double*> radius, mass;
  Untracked<const int*> offsets, neighbors, slot_row;
  UntrackedSlots history, slot_force;
  Untracked<double* [3]> force, torque;
  LaneViews(const Particles& p, const neighbor::NeighborList& list, const IndexView& slot_row_,
            const SlotVectorView& history_, const SlotVectorView& slot_force_)
      : position(p.position), velocity(p.velocity), spin(p.angular_velocity), radius(p.radius), mass(p.mass),
        offsets(list.offsets), neighbors(list.neighbors), slot_row(slot_row_), history(history_),
        slot_force(slot_force_), force(p.force), torque(p.torque) {}
};

//! The candidate test and the contact law for list slots [first, first + count) in the lanes
//! (defined in lane_pass.cpp for both updates). Returns the number of contacts; lane output t is
//! that of slot first + l.contact_slot[t]. Stores the new history (advance_history) and the slot
//! forces (keep_slot_forces).
template <TangentialUpdate update>
int law_on_lanes(const HertzMindlinParams& params, const LaneViews& v, const PeriodicBox& box, const MinimumImage& image,
                 double dt, bool advance_history, bool keep_slot_forces, int first, int count, ContactLanes& l);

//! The host pass over rows [row_begin, row_end), in chunks of list slots: (1) candidate test,
//! contact law and the stores of history and slot force (contact_law_on_lanes); (2) the
//! contacts in slot order: each row's sum added to its particle and the partner's share handed
//! to `partner`. The additions of the device pass in its order, but for the +0 of the slots out
//! of contact (which changes no bit: a sum that starts at +0 never becomes −0): the same bits.
template <class Partner>
void lane_pass(const HertzMindlinParams& params, const LaneViews& v, const PeriodicBox& box, double dt,
               bool advance_history, bool keep_slot_forces, int row_begin, int row_end, ContactLanes& l,
               const Partner& partner) {
  const auto offsets = v.offsets, neighbors = v.neighbors;
  const auto force = v.force, torque = v.torque;
  const MinimumImage image(box);
  int row = row_begin;  // the row being summed, and its sums so far
  Vec3 force_i{{0.0, 0.0, 0.0}}, torque_i{{0.0, 0.0, 0.0}};
  const auto finish_row = [&]() {
    for (int d = 0; d < 3; ++d) {
      force(row, d) += force_i[d];
      torque(row, d) += torque_i[d];
    }
    force_i = Vec3{{0.0, 0.0, 0.0}};
    torque_i = Vec3{{0.0, 0.0, 0.0}};
    ++row;
  };
  const int slot_end = offsets(row_end);
  for (int first = offsets(row_begin); first < slot_end; first += ContactLanes::kSlots) {
    const int count = slot_end - first < ContactLanes::kSlots ? slot_end - first : ContactLanes::kSlots;
    const int contacts = params.tangential_update == TangentialUpdate::lammps2021
                             ? law_on_lanes<TangentialUpdate::lammps2021>(params, v, box, image, dt, advance_history,
                                                                          keep_slot_forces, first, count, l)
                             : law_on_lanes<TangentialUpdate::time_consistent>(
                                   params, v, box, image, dt, advance_history, keep_slot_forces, first, count, l);
    partner.release(first, count);
    for (int t = 0; t < contacts; ++t) {
      const int m = l.contact_slot[t], s = first + m;
      while (offsets(row + 1) <= s) finish_row();
      for (int d = 0; d < 3; ++d) {
        force_i[d] = force_i[d] + l.force_on_i[d][t];
        torque_i[d] = torque_i[d] + l.torque_on_i[d][t];
      }
      partner(s, neighbors(s), l, t);
    }
  }
  while (row < row_end) finish_row();
}

//! The host passes' last sweep: each partner sum added to its particle and cleared (so that the
//! sums are all zero between passes; they are allocated so).
void add_partner_sums(const Kokkos::View<double* [6], MemSpace>& partner, Particles& p, int rows);

}  // namespace detail

}  // namespace polydem::physics
