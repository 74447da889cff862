#pragma once
//! Thermo output: a line to the terminal and a row of thermo.csv every N steps, plus a progress
//! line with elapsed time and ETA when stdout is a terminal.
#include <mpi.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <memory>
#include <vector>
#include <string>

#include "run/simulation.hpp"
#include "io/time_series_file.hpp"

namespace polydem::app {

struct ThermoValues {
  double kinetic_translational = 0.0;  //!< Σ ½ m v² (peculiar velocities, J)
  double kinetic_rotational = 0.0;     //!< Σ ½ I ω²
  Vec3 momentum{{0.0, 0.0, 0.0}};
};

//! Sums over the owned particles of every rank in `comm` (MPI_COMM_NULL: this process alone).
ThermoValues compute_thermo(const Particles& particles, MPI_Comm comm = MPI_COMM_NULL);

//! Further thermo columns from other modules (name, value), e.g. contact counts.
struct ThermoColumns {
  std::vector<std::string> names;
  std::vector<std::string> terminal;  //!< names also printed to the terminal (empty: all)
  std::function<std::vector<double>(const SimulationState&)> values;
};

class ThermoOutput : public StepModule {
 public:
  //! csv_path empty: terminal only. stage_steps: for the ETA. `series`: also gets every row
  //! (the HDF5 copy of the time series), may be null.
  ThermoOutput(std::int64_t interval, const std::string& csv_path, std::int64_t stage_first_step,
               std::int64_t stage_steps, bool print, ThermoColumns extra = {},
               std::shared_ptr<TimeSeriesFile> series = nullptr);
  std::string name() const override { return "thermo"; }
  void setup(SimulationState& state) override;
  void resume(SimulationState& state) override;
  void end_of_step(SimulationState& state) override;
  StepReads reads_of_step(const SimulationState& state) const override {
    const bool row = (state.step + 1 - first_step_) % interval_ == 0;
    return StepReads{row, row};
  }

 private:
  void print_header() const;
  void write(const SimulationState& state);
  std::int64_t interval_, first_step_, stage_steps_;
  bool print_;
  ThermoColumns extra_;
  std::shared_ptr<TimeSeriesFile> series_;
  std::vector<std::string> names_;  //!< every column, as in the CSV header
  std::vector<std::size_t> terminal_;  //!< indices of extra columns printed
  std::ofstream csv_;
  std::string csv_path_;
  //! Throws WriteError naming thermo.csv and the OS reason when the stream failed.
  void check_csv() const;
  std::chrono::steady_clock::time_point start_, last_progress_;
  bool tty_;
};

}  // namespace polydem::app
