#pragma once
//! The contact step module: neighbor search with a skin (rebuilt when the criterion says so,
//! particles re-sorted for locality each time, history carried over), Hertz–Mindlin forces, and
//! the safety check that stops a run whose overlaps grow too large or whose state is not finite.
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "run/simulation.hpp"
#include "core/fenced_clock.hpp"
#include "comm/ghost_exchange.hpp"
#include "neighbor/neighbor_search.hpp"
#include "neighbor/rebuild_criterion.hpp"
#include "physics/contact_forces.hpp"
#include "physics/contact_statistics.hpp"

namespace polydem::app {

//! Thrown by the safety check; the driver writes a final state file before reporting it.
struct SafetyStop : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct ContactSettings {
  std::string method = "multi";   //!< neighbor search: multi | bin | brute
  int levels = 0;                 //!< 0: automatic
  std::vector<double> level_diameters;  //!< explicit level boundaries (m); overrides `levels`
  double skin = 0.0;              //!< Verlet skin (m)
  double max_overlap_ratio = 0.05;  //!< stop when δ / min(r_i, r_j) exceeds this
  std::int64_t check_interval = 100;  //!< steps between safety checks
  comm::HaloMode halo = comm::HaloMode::multi;  //!< ghost halos per size level, or one for all
  //! Size levels of the halo table (0: one per doubling of the cut-off range). Kept apart from
  //! `levels` because a restart fixes the search's level count to the automatic choice it made,
  //! and the ghosts (hence every sum's order) must stay those of the run being continued.
  int halo_levels = 0;
};

class ContactModule : public StepModule {
 public:
  ContactModule(const ContactSettings& settings, const physics::HertzMindlinParams& params);

  std::string name() const override { return "contacts"; }
  void setup(SimulationState& state) override;
  void pre_force(SimulationState& state) override;
  void compute_forces(SimulationState& state, ForcePass pass) override;
  void end_of_step(SimulationState& state) override;
  void resume(SimulationState& state) override;
  StepReads reads_of_step(const SimulationState& state) const override;

  //! Run on several ranks: migration, ghosts and reverse forces through `exchange` at every
  //! rebuild and step. Without one, this process holds every particle (no ghosts).
  void set_exchange(std::shared_ptr<comm::GhostExchange> exchange) { exchange_ = std::move(exchange); }
  const comm::GhostExchange* exchange() const { return exchange_.get(); }

  //! Sums over the contacts of every rank (each pair is stored on exactly one).
  physics::ContactSums contact_sums(const SimulationState& state) const;
  //! The stress and stiffness sums a servo reads (physics::stress_sums), over every rank: one
  //! reduction over the ranks per command.
  physics::StressSums stress_sums(const SimulationState& state) const;
  //! Contacts per owned particle, including those stored on other ranks (size: owned particles).
  Kokkos::View<int*, MemSpace> contact_counts(const SimulationState& state) const;
  //! Contacts, the largest overlap ratio and finiteness over every rank.
  physics::ContactCheck global_check(const SimulationState& state) const;
  //! Before anything that evaluates the contact law at the end of a step (contact records for
  //! distributions and snapshots): the ghosts get their owners' velocities after the final kick.
  //! Between steps they hold the half-step ones of the last exchange, so that a pair with a ghost
  //! would see another damping than the same pair held on one rank. Collective over the ranks.
  void refresh_ghosts(const SimulationState& state) const;

  void set_friction(double friction) { forces_.set_friction(friction); }
  physics::ContactForces& forces() { return forces_; }
  const physics::ContactForces& forces() const { return forces_; }
  neighbor::NeighborSearch& search() { return *search_; }
  long long rebuilds() const { return criterion_.builds(); }
  const neighbor::RebuildCriterion& criterion() const { return criterion_; }
  const ContactSettings& settings() const { return settings_; }
  //! Size levels of the last neighbor build (the automatic choice, once made), so that a restart
  //! can ask for the same count and rebuild the same lists.
  int levels_in_use() const { return settings_.levels > 0 ? settings_.levels : search_->stats().levels; }
  //! Continue from saved contact state (restart): the neighbor list in the current particle
  //! order, its tangential history and the rebuild reference. The next pre_force decides on a
  //! rebuild exactly as the saved run would have, and setup() builds nothing.
  void restore(const neighbor::NeighborList& list, const physics::SlotVectorView& history,
               const neighbor::RebuildReference& reference);
  //! With restore() on several ranks: the ghost send lists of the run being continued (its
  //! checkpoint, on the same decomposition). The ghosts are exchanged along them at the next
  //! setup() or resume(), before anything reads them: the same ghosts in the same order, so the
  //! lists stay valid and no rebuild is taken (a bitwise continuation).
  void restore_ghosts(std::vector<std::vector<int>> send_lists);
  //! The ghosts of restore_ghosts(), if pending (collective; nothing to do otherwise). Called as
  //! soon as the restored state exists: a stage's set-up reads the contacts (the triaxial stage's
  //! d̄, diagnostics) before setup() or resume(), and the restored lists index those ghosts.
  void exchange_restored_ghosts(SimulationState& state);
  //! Continue from saved pair records instead (a restart on several ranks, or on another rank
  //! count): the next pre_force rebuilds the lists and every pair takes its history from them.
  //! `records` carriers are indices of the owned particles of the state being continued.
  void restore_records(const PairRecords& records);
  //! The next pre_force rebuilds the lists whatever the criterion says (after a multi-rank
  //! checkpoint, so that the run and its restart take the same path on).
  void request_rebuild() { rebuild_requested_ = true; }
  //! The lists and per-contact forces describe the state as it stands (not so before the first
  //! build, or after restore_records() until the next pre_force and force pass).
  bool contacts_current() const { return built_ && !pending_records_; }
  //! Time spent so far in neighbor rebuilds, force passes and ghost communication (this rank).
  const PhaseTimes& phase_times() const { return times_; }
  //! Runs the safety check now; throws SafetyStop naming the particles and the step.
  void check_safety(const SimulationState& state) const;

 private:
  void rebuild(SimulationState& state);
  //! Throws unless the last contact pass kept its per-contact forces (sums would read stale ones).
  void require_slot_forces(const SimulationState& state) const;

  ContactSettings settings_;
  std::unique_ptr<neighbor::NeighborSearch> search_;
  neighbor::RebuildCriterion criterion_;
  physics::ContactForces forces_;
  std::shared_ptr<comm::GhostExchange> exchange_;
  bool built_ = false;
  bool rebuild_requested_ = false;
  bool pending_records_ = false;  //!< restore_records() was called: rebuild from records_
  PairRecords records_;
  bool pending_ghosts_ = false;  //!< restore_ghosts() was called: exchange along ghost_lists_
  std::vector<std::vector<int>> ghost_lists_;
  PhaseTimes times_;
};

}  // namespace polydem::app
