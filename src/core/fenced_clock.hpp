#pragma once
//! Wall-clock seconds of a piece of the step, after a device fence: kernels launch
//! asynchronously on a GPU, so without the fence a phase's time would land in whichever phase
//! waits next. On OpenMP the fence costs next to nothing (kernels already end synchronously).
#include <Kokkos_Core.hpp>

#include <chrono>

namespace polydem {

class FencedClock {
 public:
  FencedClock() { restart(); }
  void restart() {
    Kokkos::fence();
    start_ = std::chrono::steady_clock::now();
  }
  //! Seconds since construction or the last lap()/restart(); restarts the clock.
  double lap() {
    Kokkos::fence();
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return seconds;
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

//! Where a run's time went (seconds): the split LAMMPS users read at the end of a run.
struct PhaseTimes {
  double neighbor = 0.0;  //!< neighbor rebuilds: locality sort, binning, list build, history transfer
  double force = 0.0;     //!< the contact force pass
  double comm = 0.0;      //!< ghost exchange: migration, borders, forward and reverse communication
  PhaseTimes& operator+=(const PhaseTimes& o) {
    neighbor += o.neighbor;
    force += o.force;
    comm += o.comm;
    return *this;
  }
};

}  // namespace polydem
