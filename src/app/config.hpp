#pragma once
//! The validated contents of an input deck. read_config() is the only place that knows the input
//! layout: each key it asks for is, by construction, the schema (see input_reader.hpp).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "protocol/sample_config.hpp"

namespace polydem::app {

class InputDocument;

struct MaterialConfig {
  double shear_modulus = 29e9;  //!< G (Pa)
  double poisson_ratio = 0.2;   //!< ν
  double density = 2650.0;      //!< ρ (kg/m^3)
  //! false: [sample] file gives the masses and the deck no density; the driver then takes the
  //! file's (Σ m / Σ V) before the run
  bool density_given = true;
  double friction = 0.3;        //!< Coulomb μ (stages may override)
  double restitution = 0.5;     //!< normal coefficient of restitution e
  double tangential_damping = 0.0;  //!< x_γt: η_t = x_γt η_n (LAMMPS mindlin's x_gamma_t)
  //! time_consistent | lammps2021 (physics/hertz_mindlin.hpp, TangentialUpdate)
  std::string tangential_update = "time_consistent";
};

struct NeighborConfig {
  std::string method = "multi";  //!< multi | bin | brute
  int levels = 0;                //!< 0 = automatic
  std::vector<double> level_diameters;  //!< explicit level boundaries (m), ascending
  double skin = 0.1;             //!< Verlet skin as a fraction of d_min
};

//! [domain]: how the box is split over MPI ranks (see comm/decomposition.hpp).
struct DomainConfig {
  std::array<int, 3> grid{{0, 0, 0}};  //!< px, py, pz; all zero = automatic (least subdomain surface)
  std::string halo = "multi";           //!< multi: one ghost halo per size level | single: the largest for all
  bool gpu_aware = false;               //!< hand device buffers to MPI (a CUDA-aware MPI) instead of host copies
};

//! One [[stage]]: "run" (plain integration, optionally at a constant box strain rate),
//! "isotropic" (stress servo to a target mean stress, ends at equilibrium) or "equilibrate"
//! (the same servo holding the stress, typically after a friction change) or "triaxial"
//! (axial compression at a rate set by an inertial number, lateral stress servo).
struct StageConfig {
  std::string type = "run";
  std::int64_t steps = 0;          //!< run: steps; servo stages: the most steps allowed
  std::optional<double> friction;  //!< μ from this stage on
  std::array<double, 3> strain_rate{{0.0, 0.0, 0.0}};  //!< run: constant box strain rate (1/s), + = extension
  double pressure = 1e5;              //!< servo stages: target mean stress p' (Pa)
  double tolerance = 0.01;            //!< |p − p_target| / p_target at equilibrium
  double unbalanced_force = 0.01;     //!< mean |F_net| / mean contact force at equilibrium
  double kinetic_energy = 1e-4;       //!< E_kin / (p_target V) at equilibrium
  double max_inertial_number = 0.01;  //!< servo strain-rate cap, as I = ε̇ d_max sqrt(ρ/p_target)
  double settle_inertial_number = 1e-3;  //!< servo rate near the target (above half of it)
  double relaxation = 5.0;            //!< servo time constant in stress-wave crossing times
  // triaxial
  double inertial_number = 1e-3;      //!< sets ε̇1 = I sqrt(ρ/p)/d
  std::string diameter = "dmax";      //!< d in I: dmax | d50 | dbar
  std::string lateral = "constant_p"; //!< constant_p | constant_lateral | constant_volume
  double lateral_stress = 1e5;        //!< σ3 for constant_lateral (Pa)
  double axial_strain = 0.02;         //!< stop at this ε1
  double wall_time = 0.0;             //!< stop after this many wall-clock seconds (0: none)
  std::int64_t control_interval = 0;  //!< triaxial: steps between servo commands (0: automatic, τ/50)
};

struct OutputConfig {
  std::string directory = "out";
  std::int64_t thermo_interval = 100;
  std::int64_t dump_interval = 0;    //!< 0: no per-particle dump
  bool kinetic_stress = false;       //!< add Σ m v ⊗ v / V to the contact stress
  std::int64_t snapshot_interval = 0;    //!< HDF5 snapshot every N steps (0: none)
  double snapshot_strain = 0.0;          //!< and every this much axial strain in triaxial stages (0: none)
  std::int64_t checkpoint_interval = 0;  //!< checkpoint every N steps (0: only on SIGTERM/SIGINT)
  int keep_checkpoints = 3;
  bool stage_checkpoints = false;        //!< also a checkpoint at the end of every stage
  //! Normal-force PDF and connectivity histogram when a triaxial stage passes these axial strains
  //! (see analysis/distributions.hpp); empty: none.
  std::vector<double> distribution_strains;
  double distribution_bin = 0.1;         //!< bin width of the force PDF, in units of <N>
  std::vector<std::string> dump_fields{"id", "position", "velocity", "angular_velocity", "force", "torque",
                                       "contacts"};
};

struct RunConfig {
  std::string input_file;
  std::optional<double> timestep;  //!< nullopt: automatic (see physics/timestep.hpp)
  std::array<double, 3> gravity{{0.0, 0.0, 0.0}};
  double max_overlap = 0.05;            //!< safety stop: δ / min(r_i, r_j) above this
  std::int64_t check_interval = 100;    //!< steps between safety checks
  MaterialConfig material;
  SampleConfig sample;
  NeighborConfig neighbor;
  DomainConfig domain;
  std::vector<StageConfig> stages;
  OutputConfig output;
};

//! Validates the whole document (throws InputError naming file, line, key and allowed range).
RunConfig read_config(InputDocument& document);

}  // namespace polydem::app
