#pragma once
//! Items grouped by an integer key, as compressed rows: the transposed index of a CSR list (the
//! slots where a particle is the partner) and the pair records by carrier are both this.
//! Deterministic: within a group, items are in ascending order whatever the thread schedule.
#include "core/types.hpp"

namespace polydem {

struct Groups {
  IntView start;   //!< groups + 1 offsets into `member`
  IntView member;  //!< item numbers, group by group, ascending within each group
};

//! Items 0 .. items−1 grouped by key(item), each key in [0, groups).
Groups group_by_key(const IntView& key, int items, int groups);

}  // namespace polydem
