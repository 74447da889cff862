#pragma once
// Test rig for the contact law: a fixed half list over chosen pairs (independent of any neighbor
// search), wrapped as a step module so that Simulation integrates it.
#include <utility>
#include <vector>

#include "run/simulation.hpp"
#include "physics/contact_forces.hpp"

namespace polydem::testing {

//! CSR half list over the given (i, j) pairs, i < j not required.
inline neighbor::NeighborList fixed_list(int count, std::vector<std::pair<int, int>> pairs) {
  std::vector<std::vector<int>> rows(count);
  for (auto [i, j] : pairs) rows[i].push_back(j);
  neighbor::NeighborList list;
  list.count = count;
  list.offsets = Kokkos::View<int*, MemSpace>("offsets", count + 1);
  list.neighbors = Kokkos::View<int*, MemSpace>("neighbors", pairs.size());
  auto ho = Kokkos::create_mirror_view(list.offsets);
  auto hn = Kokkos::create_mirror_view(list.neighbors);
  int k = 0;
  for (int i = 0; i < count; ++i) {
    ho(i) = k;
    for (int j : rows[i]) hn(k++) = j;
  }
  ho(count) = k;
  Kokkos::deep_copy(list.offsets, ho);
  Kokkos::deep_copy(list.neighbors, hn);
  return list;
}

class FixedListContacts : public app::StepModule {
 public:
  FixedListContacts(const physics::HertzMindlinParams& params, const neighbor::NeighborList& list)
      : forces(params) {
    forces.adopt_list(list, Kokkos::View<int*, MemSpace>());
  }
  std::string name() const override { return "fixed_list_contacts"; }
  void compute_forces(app::SimulationState& s, app::ForcePass pass) override {
    forces.compute(s.particles, s.box, s.timestep, pass == app::ForcePass::step);
  }
  physics::ContactForces forces;
};

inline physics::HertzMindlinParams paper_material(double restitution, double friction,
                                                  double tangential_damping = 0.0) {
  return physics::make_hertz_mindlin_params(physics::ElasticMaterial{29e9, 0.2}, restitution,
                                            tangential_damping, friction);
}

inline app::SimulationState open_box_state(const HostParticles& h, double dt) {
  app::SimulationState s;
  s.box.lo = Vec3{{-1.0, -1.0, -1.0}};
  s.box.length = Vec3{{2.0, 2.0, 2.0}};
  s.timestep = dt;
  s.particles.copy_from_host(h);
  return s;
}

}  // namespace polydem::testing
