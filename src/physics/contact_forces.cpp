#include "physics/contact_forces.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <memory>
#include <vector>
#include <stdexcept>
#include <string>

namespace polydem::physics {

namespace {

using IndexView = Kokkos::View<int*, MemSpace>;

//! The geometry and kinematics of pair (i, j) through the minimum image.
KOKKOS_INLINE_FUNCTION bool contact_kinematics(const Particles& p, const PeriodicBox& box, const MinimumImage& image,
                                               int i, int j, ContactKinematics& c) {
  const Vec3 branch = image(load3(p.position, i) - load3(p.position, j));
  const double distance2 = norm2(branch);
  const double radius_sum = p.radius(i) + p.radius(j);
  if (distance2 >= radius_sum * radius_sum) return false;
  c.distance = math::sqrt(distance2);
  c.normal = (1.0 / c.distance) * branch;
  c.overlap = radius_sum - c.distance;
  c.radius_i = p.radius(i);
  c.radius_j = p.radius(j);
  c.effective_radius = c.radius_i * c.radius_j / radius_sum;
  c.effective_mass = p.mass(i) * p.mass(j) / (p.mass(i) + p.mass(j));
  // Streaming velocities plus the affine field's difference across the branch vector.
  c.relative_velocity = load3(p.velocity, i) - load3(p.velocity, j) + box.affine_velocity(branch);
  c.angular_velocity_i = load3(p.angular_velocity, i);
  c.angular_velocity_j = load3(p.angular_velocity, j);
  return true;
}

//! Index of partner `partner` in row `row` of a CSR list, or −1.
KOKKOS_INLINE_FUNCTION int find_slot(const IndexView& offsets, const IndexView& neighbors, int row, int partner) {
  for (int s = offsets(row); s < offsets(row + 1); ++s)
    if (neighbors(s) == partner) return s;
  return -1;
}

}  // namespace

void ContactForces::adopt_list(const neighbor::NeighborList& list, const IndexView& order) {
  const int pairs = list.pairs();
  SlotVectorView history("tangential_history", pairs);
  if (list_.count > 0 && history_.extent(0) > 0) {
    const IndexView old_offsets = list_.offsets, old_neighbors = list_.neighbors;
    const SlotVectorView old_history = history_;
    const IndexView offsets = list.offsets, neighbors = list.neighbors;
    const int old_count = list_.count;
    const bool reordered = order.extent(0) > 0;
    Kokkos::parallel_for(
        "polydem::transfer_history", Kokkos::RangePolicy<ExecSpace>(0, list.count), KOKKOS_LAMBDA(const int i) {
          const int old_i = reordered ? order(i) : i;
          for (int s = offsets(i); s < offsets(i + 1); ++s) {
            const int j = neighbors(s);
            const int old_j = reordered ? order(j) : j;
            double sign = 1.0;
            int old_s = old_i < old_count ? find_slot(old_offsets, old_neighbors, old_i, old_j) : -1;
            if (old_s < 0 && old_j < old_count) {  // the pair was stored the other way round
              old_s = find_slot(old_offsets, old_neighbors, old_j, old_i);
              sign = -1.0;
            }
            for (int d = 0; d < 3; ++d) history(s, d) = old_s >= 0 ? sign * old_history(old_s, d) : 0.0;
          }
        });
  }
  install_list(list, history);
}

PairRecords ContactForces::history_records(const Particles& p) const {
  const IndexView offsets = list_.offsets, neighbors = list_.neighbors;
  const SlotVectorView history = history_;
  const ScalarView radius = p.radius;
  const IdView id = p.id;
  const int rows = list_.count;
  if (rows == 0 || history.extent(0) == 0) return PairRecords(0);
  // Count the non-zero entries per row, scan, fill in slot order (deterministic).
  IndexView start("history_record_start", rows + 1);
  Kokkos::parallel_for(
      "polydem::history_record_count", Kokkos::RangePolicy<ExecSpace>(0, rows), KOKKOS_LAMBDA(const int i) {
        int n = 0;
        for (int s = offsets(i); s < offsets(i + 1); ++s)
          if (history(s, 0) != 0.0 || history(s, 1) != 0.0 || history(s, 2) != 0.0) ++n;
        start(i) = n;
      });
  int total = 0;
  Kokkos::parallel_scan(
      "polydem::history_record_scan", Kokkos::RangePolicy<ExecSpace>(0, rows + 1),
      KOKKOS_LAMBDA(const int i, int& running, const bool final) {
        const int n = i < rows ? start(i) : 0;
        if (final) start(i) = running;
        running += n;
      },
      total);
  PairRecords records(total);
  const IndexView carrier = records.carrier;
  const IdView partner = records.partner;
  const auto value = records.value;
  Kokkos::parallel_for(
      "polydem::history_record_fill", Kokkos::RangePolicy<ExecSpace>(0, rows), KOKKOS_LAMBDA(const int i) {
        int k = start(i);
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          if (history(s, 0) == 0.0 && history(s, 1) == 0.0 && history(s, 2) == 0.0) continue;
          const int j = neighbors(s);
          const bool i_carries = carries_pair(radius(i), id(i), radius(j), id(j));
          carrier(k) = i_carries ? i : j;
          partner(k) = i_carries ? id(j) : id(i);
          // The history is of i relative to j; the record is of the carrier relative to the partner.
          const double sign = i_carries ? 1.0 : -1.0;
          for (int d = 0; d < 3; ++d) value(k, d) = sign * history(s, d);
          ++k;
        }
      });
  return records;
}

void ContactForces::adopt_list(const neighbor::NeighborList& list, const Particles& p, const PairRecords& records) {
  SlotVectorView history("tangential_history", list.pairs());
  if (records.count > 0) {
    const Groups index = index_by_carrier(records, p.size());
    const IdView partner = records.partner;
    const auto value = records.value;
    const IndexView offsets = list.offsets, neighbors = list.neighbors;
    const ScalarView radius = p.radius;
    const IdView id = p.id;
    Kokkos::parallel_for(
        "polydem::adopt_history", Kokkos::RangePolicy<ExecSpace>(0, list.count), KOKKOS_LAMBDA(const int i) {
          for (int s = offsets(i); s < offsets(i + 1); ++s) {
            const int j = neighbors(s);
            const bool i_carries = carries_pair(radius(i), id(i), radius(j), id(j));
            const int r = find_record(index, partner, i_carries ? i : j, i_carries ? id(j) : id(i));
            const double sign = i_carries ? 1.0 : -1.0;
            for (int d = 0; d < 3; ++d) history(s, d) = r >= 0 ? sign * value(r, d) : 0.0;
          }
        });
  }
  install_list(list, history);
}

void ContactForces::install_list(const neighbor::NeighborList& list, const SlotVectorView& history) {
  const int pairs = list.pairs();
  history_ = history;
  list_ = list;
  slot_force_ = SlotVectorView("slot_force", pairs);
  slot_torque_j_ = SlotVectorView("slot_torque_j", pairs);

  // Transposed index: for each particle, the slots in which it is the partner j, in slot order.
  const Groups reverse = group_by_key(list.neighbors, pairs, list.count);
  reverse_offsets_ = reverse.start;
  reverse_slots_ = reverse.member;

  // The row of every slot, for the host pass's lanes (one contiguous load per slot instead of
  // finding row ends: runs of ~4 slots cost a branch or two each, ~7 % of a step).
  slot_row_ = IndexView(Kokkos::ViewAllocateWithoutInitializing("slot_row"), pairs);
  const IndexView offsets = list.offsets, slot_row = slot_row_;
  Kokkos::parallel_for(
      "polydem::slot_rows", Kokkos::RangePolicy<ExecSpace>(0, list.count), KOKKOS_LAMBDA(const int i) {
        for (int s = offsets(i); s < offsets(i + 1); ++s) slot_row(s) = i;
      });

  // The blocks assembly's index: where each particle is a partner first (the reverse index is in
  // slot order), and room for every block's list of slots whose partner an earlier block holds.
  first_partner_slot_ = IndexView(Kokkos::ViewAllocateWithoutInitializing("first_partner_slot"), list.count);
  listed_slots_ = IndexView(Kokkos::ViewAllocateWithoutInitializing("listed_slots"), pairs);
  const IndexView first = first_partner_slot_, reverse_offsets = reverse_offsets_, reverse_slots = reverse_slots_;
  Kokkos::parallel_for(
      "polydem::first_partner_slots", Kokkos::RangePolicy<ExecSpace>(0, list.count), KOKKOS_LAMBDA(const int j) {
        first(j) = reverse_offsets(j) < reverse_offsets(j + 1) ? reverse_slots(reverse_offsets(j)) : INT_MAX;
      });
}

Assembly ContactForces::assembly_in_use() const {
  constexpr bool host_memory = Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemSpace>::accessible;
  if (!host_memory) return Assembly::gather;
  if (assembly_ != Assembly::automatic) return assembly_;
  return ExecSpace().concurrency() == 1 ? Assembly::serial : Assembly::blocks;
}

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

namespace {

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

//! contact_law_on_lanes with its compile-time switches picked once per chunk.
template <TangentialUpdate update>
int law_on_lanes(const HertzMindlinParams& params, const LaneViews& v, const PeriodicBox& box, const MinimumImage& image,
                 double dt, bool advance_history, bool keep_slot_forces, int first, int count, ContactLanes& l) {
  if (!advance_history) return contact_law_on_lanes<update, false, true>(params, v, box, image, dt, first, count, l);
  return keep_slot_forces ? contact_law_on_lanes<update, true, true>(params, v, box, image, dt, first, count, l)
                          : contact_law_on_lanes<update, true, false>(params, v, box, image, dt, first, count, l);
}

//! What the host lane pass does with the partner's share of a contact (slot s, partner j, lane
//! output t): add it to j's partner sum at once (one thread), or store it per slot for the gather
//! (and +0 for the chunk's slots out of contact, as the device pass stores).
struct PartnerSums {
  Untracked<double* [6]> sums;
  void release(int, int) const {}  // a slot out of contact adds nothing
  void operator()(int, int j, const ContactLanes& l, int t) const {
    for (int d = 0; d < 3; ++d) {
      sums(j, d) = sums(j, d) - l.force_on_i[d][t];
      sums(j, 3 + d) = sums(j, 3 + d) + l.torque_on_j[d][t];
    }
  }
};

//! The blocks assembly's partner: the share goes to j's sum at once when this block holds j's
//! first slot as a partner (then no earlier block adds to j), else it is stored per slot and the
//! slot listed, for ContactForces::compute_blocks to add after every block, in slot order.
struct BlockPartner {
  Untracked<double* [6]> sums;
  Untracked<const int*> first_partner_slot;
  UntrackedSlots slot_force, torque_on_j;
  Untracked<int*> listed;  //!< this block's list: listed(block_first_slot + k), k < *count
  int block_first_slot;
  int* count;
  void release(int, int) const {}  // a slot out of contact adds nothing
  void operator()(int s, int j, const ContactLanes& l, int t) const {
    if (first_partner_slot(j) >= block_first_slot) {
      for (int d = 0; d < 3; ++d) {
        sums(j, d) = sums(j, d) - l.force_on_i[d][t];
        sums(j, 3 + d) = sums(j, 3 + d) + l.torque_on_j[d][t];
      }
      return;
    }
    for (int d = 0; d < 3; ++d) {
      slot_force(s, d) = l.force_on_i[d][t];
      torque_on_j(s, d) = l.torque_on_j[d][t];
    }
    listed(block_first_slot + (*count)++) = s;
  }
};

struct SlotTorques {
  UntrackedSlots torque_on_j;
  void release(int first, int count) const {  // every slot of the chunk; contacts overwrite theirs
    for (int d = 0; d < 3; ++d)
      for (int s = first; s < first + count; ++s) torque_on_j(s, d) = 0.0;
  }
  void operator()(int s, int, const ContactLanes& l, int t) const {
    for (int d = 0; d < 3; ++d) torque_on_j(s, d) = l.torque_on_j[d][t];
  }
};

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

}  // namespace

// All zero between passes: allocated so, and add_partner_sums() clears what it adds.
const Kokkos::View<double* [6], MemSpace>& ContactForces::partner_sums(int rows) {
  if (static_cast<int>(partner_sums_.extent(0)) < rows)
    partner_sums_ = Kokkos::View<double* [6], MemSpace>("partner_sums", rows);
  return partner_sums_;
}

// One thread: one lane pass over all rows with the partner's share summed at once, then the
// partner sums added to the particles (the gather's order, so the same bits).
void ContactForces::compute_serial(Particles& p, const PeriodicBox& box, double dt, bool advance_history,
                                   bool keep_slot_forces) {
  const int rows = list_.count;
  const auto partner = partner_sums(rows);
  if (!lanes_) lanes_ = std::make_shared<ContactLanes>();
  lane_pass(params_, LaneViews(p, list_, slot_row_, history_, slot_force_), box, dt, advance_history,
            keep_slot_forces, 0, rows, *lanes_, PartnerSums{partner});
  slot_forces_kept_ = keep_slot_forces || !advance_history;
  add_partner_sums(partner, p, rows);
}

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
  // Two blocks per thread, taken dynamically: a thread the host stalls holds up less of the pass.
  const int blocks =
      rows == 0 ? 0 : block_count_ > 0 ? block_count_ : 2 * Kokkos::DefaultHostExecutionSpace().concurrency();
  // Kept between passes: nothing is allocated per step once the block count is set.
  std::vector<int>& first_row = block_first_row_;
  std::vector<int>& listed = block_listed_;
  first_row.assign(static_cast<std::size_t>(blocks) + 1, rows);
  listed.assign(static_cast<std::size_t>(blocks), 0);
  for (int b = 0; b < blocks; ++b) {  // the first row whose slots start at or after b / blocks of them
    const long long target = static_cast<long long>(pairs) * b / blocks;
    first_row[static_cast<std::size_t>(b)] =
        static_cast<int>(std::lower_bound(offsets.data(), offsets.data() + rows, target) - offsets.data());
  }
  const HertzMindlinParams params = params_;
  const LaneViews views(p, list_, slot_row_, history_, slot_force_);
  const Untracked<double* [6]> sums(partner);
  const Untracked<const int*> first_partner(first_partner_slot_);
  const UntrackedSlots slot_force(slot_force_), torque_on_j(slot_torque_j_);
  const Untracked<int*> listed_slots(listed_slots_);
  int* const listed_count = listed.data();
  const int* const block_row = first_row.data();
  Kokkos::parallel_for(
      "polydem::hertz_mindlin_blocks",
      Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace, Kokkos::Schedule<Kokkos::Dynamic>>(0, blocks),
      [=](const int k) {
        // Last block first: one thread then takes them in the order least like slot order, so a
        // share summed out of turn would change bits (and fail the assembly tests).
        const int b = blocks - 1 - k;
        ContactLanes lanes;  // 37 KB on this thread's stack
        const BlockPartner share{sums,         first_partner, slot_force, torque_on_j, listed_slots,
                                 offsets(block_row[b]), listed_count + b};
        lane_pass(params, views, box, dt, advance_history, keep_slot_forces, block_row[b], block_row[b + 1], lanes,
                  share);
      });
  // The listed shares: block 0 lists none (it holds the first slot of every partner it meets).
  const auto neighbors = list_.neighbors;
  listed_shares_ = 0;
  for (int b = 0; b < blocks; ++b) listed_shares_ += listed[static_cast<std::size_t>(b)];
  for (int b = 1; b < blocks; ++b)
    for (int k = 0, begin = offsets(first_row[static_cast<std::size_t>(b)]); k < listed[static_cast<std::size_t>(b)];
         ++k) {
      const int s = listed_slots_(begin + k), j = neighbors(s);
      for (int d = 0; d < 3; ++d) {
        partner(j, d) = partner(j, d) - slot_force_(s, d);
        partner(j, 3 + d) = partner(j, 3 + d) + slot_torque_j_(s, d);
      }
    }
  slot_forces_kept_ = keep_slot_forces || !advance_history;
  add_partner_sums(partner, p, rows);
}

void ContactForces::compute(Particles& p, const PeriodicBox& box, double dt, bool advance_history,
                            bool keep_slot_forces) {
  const Assembly assembly = assembly_in_use();
  if (assembly == Assembly::serial) {
    compute_serial(p, box, dt, advance_history, keep_slot_forces);
    return;
  }
  if (assembly == Assembly::blocks) {
    compute_blocks(p, box, dt, advance_history, keep_slot_forces);
    return;
  }
  slot_forces_kept_ = true;  // the gather reads them: every other path stores them
  if (assembly == Assembly::lanes) {
    // Host threads: lane passes over blocks of rows, the partner's share stored per slot, then
    // the gather.
    constexpr int kRowsPerBlock = 64;
    const int rows = list_.count;
    const int blocks = (rows + kRowsPerBlock - 1) / kRowsPerBlock;
    const HertzMindlinParams params = params_;
    const LaneViews views(p, list_, slot_row_, history_, slot_force_);
    const SlotTorques partner{slot_torque_j_};
    Kokkos::parallel_for(
        "polydem::hertz_mindlin_lanes", Kokkos::RangePolicy<Kokkos::DefaultHostExecutionSpace>(0, blocks),
        [=](const int b) {
          ContactLanes lanes;  // 37 KB on this thread's stack
          const int row_end = (b + 1) * kRowsPerBlock < rows ? (b + 1) * kRowsPerBlock : rows;
          lane_pass(params, views, box, dt, advance_history, true, b * kRowsPerBlock, row_end, lanes, partner);
        });
    gather_partner_shares(p);
    return;
  }
  // The device pass (any backend): one row per thread, the partner's share stored per slot.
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
          if (!contact_kinematics(particles, box, image, i, j, c)) {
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

ContactCheck ContactForces::check(const Particles& p, const PeriodicBox& box) const {
  const IndexView offsets = list_.offsets, neighbors = list_.neighbors;
  const Particles particles = p;
  // Max overlap ratio with its location: reduce over (ratio, slot) packed by comparing ratios.
  using MaxLoc = Kokkos::MaxLoc<double, int>;
  typename MaxLoc::value_type worst;
  int contacts = 0;
  Kokkos::parallel_reduce(
      "polydem::contact_check", Kokkos::RangePolicy<ExecSpace>(0, list_.count),
      KOKKOS_LAMBDA(const int i, typename MaxLoc::value_type& w) {
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          ContactKinematics c;
          if (!contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) continue;
          const double ratio = c.overlap / math::fmin(c.radius_i, c.radius_j);
          if (ratio > w.val) {
            w.val = ratio;
            w.loc = s;
          }
        }
      },
      MaxLoc(worst));
  Kokkos::parallel_reduce(
      "polydem::contact_count", Kokkos::RangePolicy<ExecSpace>(0, list_.count),
      KOKKOS_LAMBDA(const int i, int& count) {
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          ContactKinematics c;
          if (contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) ++count;
        }
      },
      contacts);
  // First particle (lowest index) with a non-finite state.
  int bad = p.size();
  Kokkos::parallel_reduce(
      "polydem::finite_check", Kokkos::RangePolicy<ExecSpace>(0, p.size()),
      KOKKOS_LAMBDA(const int i, int& first) {
        for (int d = 0; d < 3; ++d) {
          const double sum = particles.position(i, d) + particles.velocity(i, d) + particles.force(i, d) +
                             particles.angular_velocity(i, d) + particles.torque(i, d);
          if (!(sum == sum) || sum - sum != 0.0) first = i < first ? i : first;  // NaN or inf
        }
      },
      Kokkos::Min<int>(bad));

  ContactCheck out;
  out.contacts = contacts;
  // Only the few entries that name the culprits come back to the host.
  const auto fetch = [](const auto& view, int index) {
    auto one = Kokkos::subview(view, std::make_pair(index, index + 1));
    auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), one);
    return host(0);
  };
  if (contacts > 0 && worst.loc >= 0) {
    out.max_overlap_ratio = worst.val;
    // The row that owns slot worst.loc.
    int row = 0;
    const int slot = worst.loc;
    Kokkos::parallel_reduce(
        "polydem::slot_owner", Kokkos::RangePolicy<ExecSpace>(0, list_.count),
        KOKKOS_LAMBDA(const int i, int& owner) {
          if (offsets(i) <= slot && slot < offsets(i + 1)) owner = i;
        },
        Kokkos::Max<int>(row));
    out.worst_i = fetch(p.id, row);
    out.worst_j = fetch(p.id, fetch(neighbors, worst.loc));
  }
  if (bad < p.size()) {
    out.finite = false;
    out.non_finite_id = fetch(p.id, bad);
  }
  return out;
}

Kokkos::View<int*, MemSpace> ContactForces::contact_counts(const Particles& p, const PeriodicBox& box) const {
  const IndexView offsets = list_.offsets, neighbors = list_.neighbors;
  const IndexView reverse_offsets = reverse_offsets_, reverse_slots = reverse_slots_;
  const SlotVectorView slot_force = slot_force_;
  const Particles particles = p;
  IndexView counts("contact_counts", p.with_ghosts());
  Kokkos::parallel_for(
      "polydem::contact_counts", Kokkos::RangePolicy<ExecSpace>(0, list_.count), KOKKOS_LAMBDA(const int i) {
        int n = 0;
        ContactKinematics c;
        for (int s = offsets(i); s < offsets(i + 1); ++s)
          if (contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) ++n;
        for (int a = reverse_offsets(i); a < reverse_offsets(i + 1); ++a) {
          const int s = reverse_slots(a);
          int row = 0;  // the owner row of slot s: binary search in offsets
          int lo = 0, hi = static_cast<int>(offsets.extent(0)) - 1;
          while (hi - lo > 1) {
            const int mid = (lo + hi) / 2;
            if (offsets(mid) <= s) lo = mid;
            else hi = mid;
          }
          row = lo;
          if (contact_kinematics(particles, box, MinimumImage(box), row, i, c)) ++n;
        }
        counts(i) = n;
      });
  return counts;
}

}  // namespace polydem::physics

namespace polydem::physics {

ContactRecords ContactForces::contact_records(const Particles& p, const PeriodicBox& box) const {
  const HertzMindlinParams params = params_;
  const IndexView offsets = list_.offsets, neighbors = list_.neighbors;
  const SlotVectorView history = history_;
  const Particles particles = p;
  const int rows = list_.count;

  // Count the contacts of each row, scan to offsets, then fill each row's range in slot order:
  // the order is fixed whatever the thread schedule.
  IndexView start("contact_record_start", rows + 1);
  Kokkos::parallel_for(
      "polydem::contact_record_count", Kokkos::RangePolicy<ExecSpace>(0, rows), KOKKOS_LAMBDA(const int i) {
        int n = 0;
        ContactKinematics c;
        for (int s = offsets(i); s < offsets(i + 1); ++s)
          if (contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) ++n;
        start(i) = n;
      });
  int m = 0;
  Kokkos::parallel_scan(
      "polydem::contact_record_scan", Kokkos::RangePolicy<ExecSpace>(0, rows + 1),
      KOKKOS_LAMBDA(const int i, int& running, const bool final) {
        const int n = i < rows ? start(i) : 0;
        if (final) start(i) = running;
        running += n;
      },
      m);
  ContactRecords out;
  out.count = m;
  out.i = IndexView("contact_i", m);
  out.j = IndexView("contact_j", m);
  out.normal_force = SlotVectorView("contact_normal_force", m);
  out.tangential_force = SlotVectorView("contact_tangential_force", m);
  out.branch = SlotVectorView("contact_branch", m);
  out.overlap = Kokkos::View<double*, MemSpace>("contact_overlap", m);
  const IndexView rec_i = out.i, rec_j = out.j;
  const SlotVectorView normal_force = out.normal_force, tangential_force = out.tangential_force,
                       branch = out.branch;
  const Kokkos::View<double*, MemSpace> overlap = out.overlap;
  Kokkos::parallel_for(
      "polydem::contact_record_fill", Kokkos::RangePolicy<ExecSpace>(0, rows), KOKKOS_LAMBDA(const int i) {
        int k = start(i);
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const int j = neighbors(s);
          ContactKinematics c;
          if (!contact_kinematics(particles, box, MinimumImage(box), i, j, c)) continue;
          Vec3 displacement = load3(history, s);  // a copy: the history stays as it is
          const ContactResult r = hertz_mindlin(params, c, displacement, 0.0, false);
          const Vec3 normal_part = dot(r.force_on_i, c.normal) * c.normal;
          rec_i(k) = i;
          rec_j(k) = j;
          store3(normal_force, k, normal_part);
          store3(tangential_force, k, r.force_on_i - normal_part);
          store3(branch, k, c.distance * c.normal);
          overlap(k) = c.overlap;
          ++k;
        }
      });
  return out;
}

void ContactForces::restore(const neighbor::NeighborList& list, const SlotVectorView& history) {
  if (history.extent(0) != static_cast<std::size_t>(list.pairs()))
    throw std::runtime_error("ContactForces::restore: " + std::to_string(history.extent(0)) +
                             " history entries for a list of " + std::to_string(list.pairs()) + " pairs");
  // Drop the held list first so that adopt_list builds the transposed index without carrying
  // any history over; then the saved history replaces the zeros it starts with.
  list_ = neighbor::NeighborList{};
  history_ = SlotVectorView();
  adopt_list(list, Kokkos::View<int*, MemSpace>());
  Kokkos::deep_copy(history_, history);
}

}  // namespace polydem::physics
