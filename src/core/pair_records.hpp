#pragma once
//! Per-pair state (the tangential history of a contact) detached from the neighbor list and
//! attached to one endpoint of the pair, its carrier (see carries_pair in particles.hpp), so that
//! it follows that particle through reorders and through migration to another rank. Between
//! two list builds the run loop never touches it: it exists only while the list is rebuilt.
#include "core/grouping.hpp"
#include "core/types.hpp"

namespace polydem {

struct PairRecords {
  IntView carrier;            //!< particle index (owned) of the endpoint that carries the record
  IdView partner;             //!< global id of the other endpoint
  Kokkos::View<double* [3], MemSpace> value;  //!< the state, oriented carrier relative to partner
  int count = 0;

  PairRecords() = default;
  explicit PairRecords(int n)
      : carrier("pair_records::carrier", n), partner("pair_records::partner", n),
        value("pair_records::value", n), count(n) {}
};

//! After the particles were reordered by `order` (new index -> old index, as polydem::permute),
//! points every record at its carrier's new index.
void reorder_carriers(PairRecords& records, const IntView& order);

//! Records grouped by carrier (rows over particles), for lookups.
inline Groups index_by_carrier(const PairRecords& records, int particles) {
  return group_by_key(records.carrier, records.count, particles);
}

//! Position of the record of (carrier, partner) in `records`, or −1.
KOKKOS_INLINE_FUNCTION int find_record(const Groups& index, const IdView& partner, int carrier, GlobalId partner_id) {
  for (int a = index.start(carrier); a < index.start(carrier + 1); ++a)
    if (partner(index.member(a)) == partner_id) return index.member(a);
  return -1;
}

}  // namespace polydem
