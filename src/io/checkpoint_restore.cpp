#include "io/checkpoint_restore.hpp"

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace polydem::app {

void restore_contacts(const Checkpoint& c, ContactModule& contacts) {
  const ContactSettings& s = contacts.settings();
  const auto refuse = [&](const std::string& what) {
    throw std::runtime_error("restart: " + what + " (the neighbor lists would differ from the checkpointed run's)");
  };
  if (s.method != c.neighbor_method)
    refuse("the contact module searches with '" + s.method + "', the checkpoint with '" + c.neighbor_method + "'");
  if (s.skin != c.skin)
    refuse("the contact module's skin is " + std::to_string(s.skin) + " m, the checkpoint's " +
           std::to_string(c.skin) + " m");
  contacts.set_friction(c.friction);
  if (!c.has_list()) {
    // Records by id -> carriers' indices in this rank's particles.
    const auto ids = Kokkos::create_mirror_view_and_copy(HostSpace(), c.state.particles.id);
    std::map<GlobalId, int> index;
    for (int i = 0; i < c.state.particles.size(); ++i) index[ids(i)] = i;
    std::vector<std::size_t> mine;
    for (std::size_t k = 0; k < c.record_carrier.size(); ++k)
      if (index.count(c.record_carrier[k])) mine.push_back(k);
    PairRecords records(static_cast<int>(mine.size()));
    auto carrier = Kokkos::create_mirror_view(records.carrier);
    auto partner = Kokkos::create_mirror_view(records.partner);
    auto value = Kokkos::create_mirror_view(records.value);
    for (std::size_t m = 0; m < mine.size(); ++m) {
      carrier(m) = index.at(c.record_carrier[mine[m]]);
      partner(m) = c.record_partner[mine[m]];
      for (int d = 0; d < 3; ++d) value(m, d) = c.record_value[3 * mine[m] + static_cast<std::size_t>(d)];
    }
    Kokkos::deep_copy(records.carrier, carrier);
    Kokkos::deep_copy(records.partner, partner);
    Kokkos::deep_copy(records.value, value);
    contacts.restore_records(records);
    return;
  }
  if (s.method == "multi" && s.levels != c.neighbor_levels)
    refuse("make the contact module with levels = " + std::to_string(c.neighbor_levels) +
           " (the count the checkpointed run used), not " + std::to_string(s.levels));
  contacts.restore(c.list, c.tangential_history, c.rebuild);
  // Several ranks on the writer's decomposition: the ghosts the lists index, as they were.
  if (c.ranks > 1) contacts.restore_ghosts(c.ghost_send_lists);
}

}  // namespace polydem::app
