#pragma once
//! Thermo output: a line to the terminal and a row of thermo.csv every N steps, plus a progress
//! line with elapsed time and ETA (from the stage's real end, StageEnd) when stdout is a terminal.
#include <mpi.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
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

//! How a stage ends, for the ETA of the progress line. Every stage also ends at its step count
//! (steps, max_steps): the ETA is that of the earliest end that can be foreseen.
struct StageEnd {
  enum class Kind {
    steps,          //!< at its step count (a run stage)
    measure,        //!< when `fraction` reaches 1 (a triaxial stage: axial strain / target), or earlier
                    //!< at its max steps or wall-time budget
    unforeseeable,  //!< at a state that cannot be foreseen (a servo's equilibrium): "ETA unknown"
  };
  Kind kind = Kind::steps;
  std::function<double(const SimulationState&)> fraction;  //!< Kind::measure: 0 at the start, 1 at the end
  std::string measure_name;                                //!< Kind::measure: for the line, e.g. "axial strain"
  double wall_seconds = 0.0;  //!< a wall-clock budget from the stage's (re)start, 0: none
};

//! Where a stage stands for its ETA: seconds since the (re)start, fractions of the step count and of
//! the stage's own measure (StageEnd::fraction) at the (re)start and now.
struct StageProgress {
  double elapsed = 0.0;
  double steps_from = 0.0, steps_now = 0.0;
  double measure_from = 0.0, measure_now = 0.0;
};

//! Seconds to the stage's end at the rates since its (re)start (eta_seconds of each measure), the
//! earliest of its ends; nullopt when the end cannot be foreseen (Kind::unforeseeable) or nothing
//! has moved yet.
std::optional<double> stage_eta(const StageEnd& end, const StageProgress& progress);

class ThermoOutput : public StepModule {
 public:
  //! csv_path empty: terminal only. stage_steps: for the ETA. `series`: also gets every row
  //! (the HDF5 copy of the time series), may be null.
  ThermoOutput(std::int64_t interval, const std::string& csv_path, std::int64_t stage_first_step,
               std::int64_t stage_steps, bool print, ThermoColumns extra = {},
               std::shared_ptr<TimeSeriesFile> series = nullptr);
  std::string name() const override { return "thermo"; }
  //! Columns before the extra ones: step, time, the two kinetic energies, volume.
  static constexpr int base_columns = 5;
  void setup(SimulationState& state) override;
  void after_setup(SimulationState& state) override;
  void resume(SimulationState& state) override;
  void end_of_step(SimulationState& state) override;
  //! How the stage ends (default: at stage_steps), for the progress line's ETA.
  void set_stage_end(StageEnd end) { end_ = std::move(end); }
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
  StageEnd end_;
  double steps_from_ = 0.0, measure_from_ = 0.0;  //!< fractions at the (re)start
};

}  // namespace polydem::app
