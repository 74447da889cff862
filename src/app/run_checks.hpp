#pragma once
//! The checks of a run's start that need the sample (or checkpoint): the box against the largest
//! cut-off, the subdomains against the ghost halo, the time step against its stability limit, the
//! initial overlaps against [run] max_overlap, the deck's density against a sample file's masses.
//! Host code over the whole sample (rank 0's copy); the driver runs them in its phase 1, before
//! any output, and `--check` runs the same phase.
#include <cstddef>
#include <string>

#include "core/box.hpp"
#include "core/particles.hpp"

namespace polydem::app {

//! The worst overlap of a configuration: δ / min(r_i, r_j) of the pair with the largest ratio
//! (0 and ids -1 when no two spheres touch). Cell grids per size level (radius doublings), each
//! pair seen once: O(N) for any size ratio.
struct WorstOverlap {
  double ratio = 0.0;
  GlobalId id_i = -1, id_j = -1;
  double overlap = 0.0;  //!< δ (m)
};
WorstOverlap worst_overlap(const PeriodicBox& box, const HostParticles& particles);

//! The time step above which the run is refused: sqrt(m_min / K_max), ten times the automatic
//! value 0.1 sqrt(m_min / K_max) and half the undamped limit 2 sqrt(m / k) of velocity Verlet for
//! the stiffest contact (K_max at 2 % of d_max) on the lightest particle.
double stable_timestep_limit(double automatic_timestep);

//! Σ m / Σ (4/3 π r³): the density that the particles' masses give.
double mass_density(const HostParticles& particles);

//! The largest relative difference |ρ_i − ρ| / ρ over the particles, ρ_i = m_i / (4/3 π r_i³).
double largest_density_difference(const HostParticles& particles, double density);

}  // namespace polydem::app
