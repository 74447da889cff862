#include "physics/contact_forces.hpp"

#include <climits>
#include <stdexcept>
#include <string>

#include "physics/contact_kinematics.hpp"

// The interface of the contact loops: list adoption with history transfer, the path choice, the
// scans and records. Each assembly path is in its own file: assembly_gather.cpp (the device
// pass), assembly_serial.cpp, assembly_lanes.cpp and assembly_blocks.cpp (the host passes, over
// lane_pass.hpp).
namespace polydem::physics {

namespace {

using IndexView = Kokkos::View<int*, MemSpace>;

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

PairRecords ContactForces::history_records(const Particles& p, IndexView* slots) const {
  const IndexView offsets = list_.offsets, neighbors = list_.neighbors;
  const SlotVectorView history = history_;
  const ScalarView radius = p.radius;
  const IdView id = p.id;
  const int rows = list_.count;
  if (slots) *slots = IndexView("history_record_slot", 0);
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
  const IndexView slot = slots ? IndexView("history_record_slot", total) : IndexView();
  if (slots) *slots = slot;
  const bool with_slots = slots != nullptr;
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
          if (with_slots) slot(k) = i_carries ? s : -1 - s;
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
  // Per-slot partner torques: only the lanes and gather assemblies store them; allocated by the
  // first pass that does (24 bytes a slot, ~100 bytes a particle, that host threads never need).
  slot_torque_j_ = SlotVectorView();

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

  // The blocks assembly's per-slot choice (direct_share_) is made by its first pass over this
  // list: one thread never needs it.
  direct_share_ = Kokkos::View<unsigned char*, MemSpace>();
}

Assembly ContactForces::assembly_in_use() const {
  constexpr bool host_memory = Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemSpace>::accessible;
  if (!host_memory) return Assembly::gather;
  if (assembly_ != Assembly::automatic) return assembly_;
  return ExecSpace().concurrency() == 1 ? Assembly::serial : Assembly::blocks;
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
  if (slot_torque_j_.extent(0) != static_cast<std::size_t>(list_.pairs()))
    slot_torque_j_ = SlotVectorView("slot_torque_j", list_.pairs());
  slot_forces_kept_ = true;  // the gather reads them: every other path stores them
  if (assembly == Assembly::lanes)
    compute_lanes(p, box, dt, advance_history);
  else
    compute_gather(p, box, dt, advance_history);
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
          if (!detail::contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) continue;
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
          if (detail::contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) ++count;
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
          if (detail::contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) ++n;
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
          if (detail::contact_kinematics(particles, box, MinimumImage(box), row, i, c)) ++n;
        }
        counts(i) = n;
      });
  return counts;
}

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
          if (detail::contact_kinematics(particles, box, MinimumImage(box), i, neighbors(s), c)) ++n;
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
          if (!detail::contact_kinematics(particles, box, MinimumImage(box), i, j, c)) continue;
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
