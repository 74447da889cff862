#include "core/grouping.hpp"

namespace polydem {

Groups group_by_key(const IntView& key, int items, int groups) {
  IntView counts("grouping::counts", groups + 1);
  Kokkos::parallel_for(
      "polydem::group_count", Kokkos::RangePolicy<ExecSpace>(0, items),
      KOKKOS_LAMBDA(const int k) { Kokkos::atomic_add(&counts(key(k)), 1); });
  IntView start("grouping::start", groups + 1);
  Kokkos::parallel_scan(
      "polydem::group_scan", Kokkos::RangePolicy<ExecSpace>(0, groups + 1),
      KOKKOS_LAMBDA(const int g, int& running, const bool final) {
        if (final) start(g) = running;
        running += g < groups ? counts(g) : 0;
      });
  IntView cursor("grouping::cursor", groups);
  IntView member(Kokkos::ViewAllocateWithoutInitializing("grouping::member"), items);
  Kokkos::parallel_for(
      "polydem::group_fill", Kokkos::RangePolicy<ExecSpace>(0, items), KOKKOS_LAMBDA(const int k) {
        const int g = key(k);
        member(start(g) + Kokkos::atomic_fetch_add(&cursor(g), 1)) = k;
      });
  // The fill order is racy; sorting each (short) group makes it deterministic.
  Kokkos::parallel_for(
      "polydem::group_sort", Kokkos::RangePolicy<ExecSpace>(0, groups), KOKKOS_LAMBDA(const int g) {
        for (int a = start(g) + 1; a < start(g + 1); ++a) {
          const int value = member(a);
          int b = a - 1;
          while (b >= start(g) && member(b) > value) {
            member(b + 1) = member(b);
            --b;
          }
          member(b + 1) = value;
        }
      });
  return Groups{start, member};
}

}  // namespace polydem
