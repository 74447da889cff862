#pragma once
//! Whole samples in and out of a decomposed run, host-side and only at start-up and for final
//! files: the root rank's sample is dealt out to the owners (scatter_particles), and the owned
//! particles of every rank are collected on the root for a data file (gather_particles). Only
//! the root ever holds all particles; the step loop never calls these.
#include "comm/decomposition.hpp"
#include "core/particles.hpp"

namespace polydem::comm {

//! Every rank gets the particles of `on_root` (read on rank 0 only) that lie in its subdomain.
HostParticles scatter_particles(const HostParticles& on_root, const PeriodicBox& box, const Decomposition& dec);
//! This rank's share of a sample that every rank holds whole (tests and benchmarks that make the
//! same sample everywhere; a run deals out rank 0's sample with scatter_particles instead).
HostParticles owned_part(const HostParticles& all, const PeriodicBox& box, const Decomposition& dec);

//! Every rank r gets the particles of `on_root` with destination[i] == r, in their order there.
HostParticles scatter_particles_to(const HostParticles& on_root, const std::vector<int>& destination, MPI_Comm comm);

//! The owned particles of every rank on rank 0, ordered by global id (by_id) or rank by rank in
//! each rank's order; other ranks get none.
HostParticles gather_particles(const Particles& owned, MPI_Comm comm, bool by_id = true);

}  // namespace polydem::comm
