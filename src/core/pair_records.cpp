#include "core/pair_records.hpp"

namespace polydem {

void reorder_carriers(PairRecords& records, const IntView& order) {
  const int n = static_cast<int>(order.extent(0));
  IntView new_index(Kokkos::ViewAllocateWithoutInitializing("pair_records::new_index"), n);
  Kokkos::parallel_for(
      "polydem::invert_order", Kokkos::RangePolicy<ExecSpace>(0, n),
      KOKKOS_LAMBDA(const int i) { new_index(order(i)) = i; });
  const IntView carrier = records.carrier;
  Kokkos::parallel_for(
      "polydem::reorder_carriers", Kokkos::RangePolicy<ExecSpace>(0, records.count),
      KOKKOS_LAMBDA(const int r) { carrier(r) = new_index(carrier(r)); });
}

PairRecordIndex index_by_carrier(const PairRecords& records, int particles) {
  PairRecordIndex index;
  const IntView carrier = records.carrier;
  const IdView partner = records.partner;
  IntView counts("pair_records::counts", particles + 1);
  Kokkos::parallel_for(
      "polydem::record_count", Kokkos::RangePolicy<ExecSpace>(0, records.count),
      KOKKOS_LAMBDA(const int r) { Kokkos::atomic_increment(&counts(carrier(r))); });
  IntView start("pair_records::start", particles + 1);
  Kokkos::parallel_scan(
      "polydem::record_scan", Kokkos::RangePolicy<ExecSpace>(0, particles + 1),
      KOKKOS_LAMBDA(const int i, int& running, const bool final) {
        if (final) start(i) = running;
        running += i < particles ? counts(i) : 0;
      });
  IntView cursor("pair_records::cursor", particles);
  IntView record(Kokkos::ViewAllocateWithoutInitializing("pair_records::record"), records.count);
  Kokkos::parallel_for(
      "polydem::record_fill", Kokkos::RangePolicy<ExecSpace>(0, records.count), KOKKOS_LAMBDA(const int r) {
        const int c = carrier(r);
        record(start(c) + Kokkos::atomic_fetch_add(&cursor(c), 1)) = r;
      });
  // The fill order is racy; sorting each short group by partner id makes lookups independent of it.
  Kokkos::parallel_for(
      "polydem::record_sort", Kokkos::RangePolicy<ExecSpace>(0, particles), KOKKOS_LAMBDA(const int c) {
        for (int a = start(c) + 1; a < start(c + 1); ++a) {
          const int value = record(a);
          int b = a - 1;
          while (b >= start(c) && partner(record(b)) > partner(value)) {
            record(b + 1) = record(b);
            --b;
          }
          record(b + 1) = value;
        }
      });
  index.start = start;
  index.record = record;
  return index;
}

}  // namespace polydem
