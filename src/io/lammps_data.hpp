#pragma once
//! LAMMPS data files, atom_style sphere ("id type diameter density x y z"), so that configurations
//! move between polydem and LAMMPS. A Velocities section ("id vx vy vz wx wy wz") is read and
//! written too. Only orthogonal, periodic boxes.
#include <string>

#include "core/box.hpp"
#include "core/particles.hpp"

namespace polydem::app {

struct LammpsData {
  PeriodicBox box;
  HostParticles particles;  //!< mass and inertia derived from diameter and density
  std::vector<int> type;    //!< LAMMPS atom type of each particle (1 if not read)
};

//! Throws std::runtime_error naming the file and line on malformed input.
LammpsData read_lammps_data(const std::string& path);

//! Writes atomically (temporary file, then rename). Density is recovered from mass and radius.
void write_lammps_data(const std::string& path, const PeriodicBox& box, const HostParticles& particles,
                       const std::string& title = "polydem configuration");

}  // namespace polydem::app
