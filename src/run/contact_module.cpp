#include "run/contact_module.hpp"

#include "run/rank_reduce.hpp"

#include <cstdio>
#include <limits>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace polydem::app {

ContactModule::ContactModule(const ContactSettings& settings, const physics::HertzMindlinParams& params)
    : settings_(settings),
      search_(neighbor::make_neighbor_search(settings.method,
                                             neighbor::LevelSpec{settings.levels, settings.level_diameters})),
      forces_(params) {}

// The rebuild, in the order the pieces depend on each other: the history leaves the old list as
// records on each pair's carrier; particles go to their owner ranks (records with them) and are
// sorted for locality (records renumbered); ghosts are appended; the new list is built over
// owned particles and ghosts and takes each pair's history back from its carrier's records.
void ContactModule::rebuild(SimulationState& state) {
  FencedClock clock;
  Particles& particles = state.particles;
  PairRecords records = pending_records_ ? records_ : built_ ? forces_.history_records(particles) : PairRecords(0);
  pending_records_ = false;
  records_ = PairRecords();
  rebuild_requested_ = false;
  particles.resize_ghosts(0);
  wrap_positions(state.box, particles.position, particles.size());
  if (exchange_) {
    const comm::HaloTable halos =
        comm::make_halo_table(exchange_->comm(), particles, settings_.skin, settings_.halo_levels, settings_.halo);
    // The same check on every rank (the table is global), before anything that could wait.
    neighbor::require_box_fits(state.box, halos.largest());
    exchange_->set_halos(halos, settings_.skin);
    times_.neighbor += clock.lap();
    exchange_->migrate(particles, state.box, records);
    times_.comm += clock.lap();
  }
  const auto order = search_->locality_order(particles, state.box, settings_.skin);
  permute(particles, order);
  reorder_carriers(records, order);
  times_.neighbor += clock.lap();
  if (exchange_) exchange_->borders(particles, state.box);
  times_.comm += clock.lap();
  neighbor::NeighborList list;
  search_->build(particles, state.box, settings_.skin, list);
  search_->release_scratch();
  forces_.adopt_list(list, particles, records);
  criterion_.record_build(particles, state.box, settings_.skin);
  times_.neighbor += clock.lap();
  if (!built_ && (!exchange_ || exchange_->decomposition().rank() == 0)) {
    search_->print_levels(std::cout);
    if (exchange_ && exchange_->decomposition().ranks() > 1)
      std::cout << "domain: " << exchange_->decomposition().describe() << ", "
                << (settings_.halo == comm::HaloMode::multi ? "multi" : "single") << "-halo ghosts, rank 0 holds "
                << particles.size() << " particles and " << particles.ghosts() << " ghosts\n";
    std::cout.flush();
  }
  built_ = true;
}

void ContactModule::require_slot_forces(const SimulationState& state) const {
  if (!forces_.slot_forces_kept())
    throw std::logic_error("step " + std::to_string(state.step) +
                           ": stress sums asked for, but no module said it reads them at this step "
                           "(StepModule::reads_of_step), so the contact pass did not keep its per-contact forces");
}

physics::ContactSums ContactModule::contact_sums(const SimulationState& state) const {
  require_slot_forces(state);
  physics::ContactSums sums = physics::contact_sums(forces_, state.particles, state.box);
  if (exchange_) sum_over_ranks(exchange_->comm(), sums);
  return sums;
}

physics::StressSums ContactModule::stress_sums(const SimulationState& state) const {
  require_slot_forces(state);
  physics::StressSums sums = physics::stress_sums(forces_, state.particles, state.box);
  if (exchange_) sum_over_ranks(exchange_->comm(), sums);
  return sums;
}

void ContactModule::refresh_ghosts(const SimulationState& state) const {
  if (!exchange_) return;
  Particles particles = state.particles;  // shares the views: only the ghost entries change
  exchange_->forward(particles);
}

Kokkos::View<int*, MemSpace> ContactModule::contact_counts(const SimulationState& state) const {
  Kokkos::View<int*, MemSpace> counts = forces_.contact_counts(state.particles, state.box);
  if (exchange_) exchange_->reverse_sum(counts);
  Kokkos::resize(counts, state.particles.size());
  return counts;
}

physics::ContactCheck ContactModule::global_check(const SimulationState& state) const {
  physics::ContactCheck c = forces_.check(state.particles, state.box);
  if (!exchange_ || exchange_->decomposition().ranks() == 1) return c;
  MPI_Comm comm = exchange_->comm();
  MPI_Allreduce(MPI_IN_PLACE, &c.contacts, 1, MPI_INT, MPI_SUM, comm);
  struct {
    double value;
    int rank;
  } worst{c.max_overlap_ratio, exchange_->decomposition().rank()};
  MPI_Allreduce(MPI_IN_PLACE, &worst, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm);
  c.max_overlap_ratio = worst.value;
  long long ids[2] = {static_cast<long long>(c.worst_i), static_cast<long long>(c.worst_j)};
  MPI_Bcast(ids, 2, MPI_LONG_LONG, worst.rank, comm);
  c.worst_i = ids[0];
  c.worst_j = ids[1];
  long long bad = c.finite ? std::numeric_limits<long long>::max() : static_cast<long long>(c.non_finite_id);
  MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_LONG_LONG, MPI_MIN, comm);
  c.finite = bad == std::numeric_limits<long long>::max();
  c.non_finite_id = c.finite ? -1 : bad;
  return c;
}

void ContactModule::restore(const neighbor::NeighborList& list, const physics::SlotVectorView& history,
                            const neighbor::RebuildReference& reference) {
  forces_.restore(list, history);
  criterion_.restore(reference);
  built_ = true;
}

void ContactModule::restore_records(const PairRecords& records) {
  records_ = records;
  pending_records_ = true;
  rebuild_requested_ = true;
  built_ = true;  // levels were printed by the run being continued
}

void ContactModule::restore_ghosts(std::vector<std::vector<int>> send_lists) {
  ghost_lists_ = std::move(send_lists);
  pending_ghosts_ = true;
}

void ContactModule::exchange_restored_ghosts(SimulationState& state) {
  if (!pending_ghosts_) return;
  pending_ghosts_ = false;
  if (exchange_) exchange_->restore_borders(state.particles, state.box, ghost_lists_);
  ghost_lists_.clear();
}

void ContactModule::resume(SimulationState& state) { exchange_restored_ghosts(state); }

void ContactModule::setup(SimulationState& state) {
  exchange_restored_ghosts(state);
  // Also a rebuild asked for (records of a restart): later modules' set-up sees the contacts.
  bool rebuild_now = !built_ || rebuild_requested_;
  if (exchange_) rebuild_now = any_rank(exchange_->comm(), rebuild_now);
  if (rebuild_now) {
    rebuild(state);
  } else if (exchange_) {
    // The set-up pass sees the ghosts' owners as they are now (full-step velocities), as one
    // rank sees its particles and as a restart from a stage-end checkpoint sees them; the last
    // step's exchange left them half a kick behind.
    exchange_->forward(state.particles);
  }
}

void ContactModule::pre_force(SimulationState& state) {
  bool rebuild_now =
      !built_ || rebuild_requested_ || criterion_.needs_rebuild(state.particles, state.box, state.step_drift);
  if (exchange_) rebuild_now = any_rank(exchange_->comm(), rebuild_now);  // every rank rebuilds together
  if (rebuild_now) {
    rebuild(state);
  } else if (exchange_) {
    FencedClock clock;
    exchange_->forward(state.particles);
    times_.comm += clock.lap();
  }
}

void ContactModule::compute_forces(SimulationState& state, ForcePass pass) {
  FencedClock clock;
  forces_.compute(state.particles, state.box, state.timestep, pass == ForcePass::step, state.keep_contact_forces);
  times_.force += clock.lap();
  if (exchange_) {
    exchange_->reverse_forces(state.particles);
    times_.comm += clock.lap();
  }
}

StepReads ContactModule::reads_of_step(const SimulationState& state) const {
  // The safety check reads positions, velocities and forces, not the per-contact forces.
  return StepReads{false, (state.step + 1) % settings_.check_interval == 0};
}

void ContactModule::end_of_step(SimulationState& state) {
  if (state.step % settings_.check_interval == 0) check_safety(state);
}

void ContactModule::check_safety(const SimulationState& state) const {
  const physics::ContactCheck c = global_check(state);
  std::ostringstream why;
  if (!c.finite)
    why << "step " << state.step << ": non-finite position, velocity or force of particle id "
        << c.non_finite_id << " (time step too large, or overlapping input?)";
  else if (c.max_overlap_ratio > settings_.max_overlap_ratio)
    why << "step " << state.step << ": overlap of particles id " << c.worst_i << " and id " << c.worst_j
        << " is " << c.max_overlap_ratio << " of the smaller radius, above [run] max_overlap = "
        << settings_.max_overlap_ratio << " (time step too large or loading too fast?)";
  if (!why.str().empty()) throw SafetyStop(why.str());
}

}  // namespace polydem::app
