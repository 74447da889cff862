#pragma once
//! Per-particle dump: chosen fields as CSV with a header row, one file per dumped step
//! (DIR/dump_STEP.csv, written atomically), at step 0 of the run and every N steps, so that
//! results can be compared with other codes by script.
#include <functional>
#include <string>
#include <vector>

#include "run/simulation.hpp"

namespace polydem::app {

//! Field names accepted in [output] dump_fields.
const std::vector<std::string>& dump_field_names();

class DumpOutput : public StepModule {
 public:
  using ContactCounter = std::function<Kokkos::View<int*, MemSpace>(const SimulationState&)>;
  DumpOutput(std::string directory, std::int64_t interval, std::vector<std::string> fields,
             ContactCounter contact_counts);
  std::string name() const override { return "dump"; }
  void after_setup(SimulationState& state) override;
  void end_of_step(SimulationState& state) override;
  StepReads reads_of_step(const SimulationState& state) const override {
    const bool write = (state.step + 1) % interval_ == 0;
    return StepReads{write, write};
  }
  //! Writes DIR/dump_STEP.csv now.
  void write(const SimulationState& state) const;

 private:
  std::string directory_;
  std::int64_t interval_;
  std::vector<std::string> fields_;
  ContactCounter contact_counts_;
};

}  // namespace polydem::app
