#pragma once
//! Restore: putting a loaded checkpoint's contact state into the contact module of a run.
//!
//! Continuing exactly: restore into a ContactModule made with the checkpoint's method, skin and
//! level count, build the Simulation from the restored state, and run on WITHOUT
//! Simulation::setup() for the interrupted stage: the set-up force pass recomputes sliding
//! contacts' forces with a last-bit difference, whereas the saved forces are those the next half
//! kick of the uninterrupted run uses.
#include "io/checkpoint.hpp"

namespace polydem::app {

//! Puts the contact state of a loaded checkpoint into `contacts` (a module made for the restart:
//! its method and skin must be the checkpoint's and, for "multi" with a stored list, its level
//! count checkpoint.neighbor_levels; otherwise throws, since the lists would differ). Sets
//! friction. Without a usable list (has_list() false) the records go in (restore_records).
void restore_contacts(const Checkpoint& checkpoint, ContactModule& contacts);

}  // namespace polydem::app
