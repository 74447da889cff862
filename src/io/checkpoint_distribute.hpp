#pragma once
//! Distribution: dealing a checkpoint that rank 0 loaded out to the ranks of a restart. On the
//! writer's rank count each rank gets its own stored run of particles (a bitwise continuation);
//! on another count the particles are dealt out by position and the pair records follow their
//! carriers: the same physics, with sums in another order.
#include "comm/decomposition.hpp"
#include "io/checkpoint.hpp"

namespace polydem::app {

//! A restart on several ranks: rank 0 loads the file (`on_root`, ignored elsewhere) and every
//! rank gets its part: on the writer's rank count each rank its own stored run of particles, in
//! order; otherwise the particles of its subdomain. Records go with their carriers; scalars and
//! extras to all. Collective over dec.comm().
Checkpoint distribute_checkpoint(const Checkpoint* on_root, const comm::Decomposition& dec);

}  // namespace polydem::app
