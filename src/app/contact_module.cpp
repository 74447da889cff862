#include "app/contact_module.hpp"

#include <cstdio>
#include <iostream>
#include <sstream>

namespace polydem::app {

ContactModule::ContactModule(const ContactSettings& settings, const physics::HertzMindlinParams& params)
    : settings_(settings),
      search_(neighbor::make_neighbor_search(settings.method,
                                             neighbor::LevelSpec{settings.levels, settings.level_diameters})),
      forces_(params) {}

void ContactModule::rebuild(SimulationState& state) {
  Particles& particles = state.particles;
  wrap_positions(state.box, particles.position, particles.size());
  const auto order = search_->locality_order(particles, state.box, settings_.skin);
  permute(particles, order);
  // A new list object: the search may reuse a list's storage, and adopt_list still reads the
  // previous list (held by forces_) to carry the history over.
  neighbor::NeighborList list;
  search_->build(particles, state.box, settings_.skin, list);
  forces_.adopt_list(list, order);
  criterion_.record_build(particles, state.box, settings_.skin);
  if (!built_) {
    search_->print_levels(std::cout);
    std::cout.flush();
  }
  built_ = true;
}

void ContactModule::restore(const neighbor::NeighborList& list, const physics::SlotVectorView& history,
                            const neighbor::RebuildReference& reference) {
  forces_.restore(list, history);
  criterion_.restore(reference);
  built_ = true;
}

void ContactModule::setup(SimulationState& state) {
  if (!built_) rebuild(state);
}

void ContactModule::pre_force(SimulationState& state) {
  if (!built_ || criterion_.needs_rebuild(state.particles, state.box)) rebuild(state);
}

void ContactModule::compute_forces(SimulationState& state, ForcePass pass) {
  forces_.compute(state.particles, state.box, state.timestep, pass == ForcePass::step);
}

void ContactModule::end_of_step(SimulationState& state) {
  if (state.step % settings_.check_interval == 0) check_safety(state);
}

void ContactModule::check_safety(const SimulationState& state) const {
  const physics::ContactCheck c = forces_.check(state.particles, state.box);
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
