#pragma once
//! The [sample] settings of a deck: what sample generation (protocol/sample.hpp) makes or reads.
//! Apart from the sample so that app/config.hpp can hold it without the sample's Kokkos types.
#include <cstdint>
#include <string>
#include <vector>

namespace polydem::app {

struct SampleConfig {
  std::string file;              //!< LAMMPS data file to read; empty = generate a random cloud
  std::string psd = "log-linear";  //!< mono | log-linear | linear | curve
  //! psd = "curve": grading points (diameter m, fraction of volume passing), from `grading` or
  //! `grading_file`.
  std::vector<double> grading_diameter, grading_passing;
  double size_ratio = 1.0;       //!< χ = d_max / d_min
  double d_max = 1e-3;           //!< largest diameter (m)
  std::int64_t particles = 1000;
  std::uint64_t seed = 1;
  double solid_fraction = 0.1;   //!< of the generated non-touching cloud
  std::vector<int> frozen_types; //!< LAMMPS atom types (of `file`) whose velocities are held
  //! LAMMPS atom types (of `file`) whose angular velocity is held (torques ignored; translation free)
  std::vector<int> fixed_rotation_types;
};

}  // namespace polydem::app
