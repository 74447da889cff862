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

}  // namespace polydem
