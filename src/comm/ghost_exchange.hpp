#pragma once
//! Particles and their ghosts across the subdomains of a Decomposition, LAMMPS-style: at each
//! neighbor-list rebuild, migrate() hands particles that left a subdomain to their new owner
//! (with the pair records they carry) and borders() appends the ghosts this rank's search needs;
//! every step forward() refreshes ghost positions and velocities and, after the pair forces,
//! reverse_forces() adds what the pairs did to ghosts into their owners (Newton's third law
//! across ranks: each pair is computed once, on the rank owning its carrier).
//!
//! Frame: every rank sees the global periodic box. A ghost holds its owner's position exactly
//! (no image shift); the search and the force loop take separations by minimum image, so a pair
//! gives the same bits on every rank and at every rank count. A direction with one subdomain
//! exchanges nothing: the minimum image already covers it, so the one-rank run is this code
//! with no messages.
//!
//! Multi-halo: a ghost is sent only as far as a search may need it. Pair (i, j) is stored by its
//! carrier i, the smaller sphere (carries_pair), whose rank needs j within r_i + r_j + skin of
//! its subdomain, at most 2 R_b + skin for j in size level b with largest radius R_b: the halo
//! of level b. Small particles are thus sent only across the small halo; large ones across the
//! large one. HaloMode::single sends everyone across the largest (for comparison).
//!
//! Exchanges go dimension by dimension (x, y, z), each forwarding the ghosts received before,
//! so edge and corner ghosts arrive in two or three hops and never twice. Buffers are packed
//! and unpacked on the device; MPI gets host copies unless gpu_aware is set (then device
//! pointers, for a CUDA-aware MPI).
#include <mpi.h>

#include <vector>

#include "comm/decomposition.hpp"
#include "core/box.hpp"
#include "core/pair_records.hpp"
#include "core/particles.hpp"

namespace polydem::comm {

enum class HaloMode { multi, single };

//! Most size levels a halo table holds.
constexpr int kMaxHaloLevels = 16;

//! Halo width per size level: the level's largest 2 r + skin (the cut-off of its largest pair).
struct HaloTable {
  Kokkos::Array<double, kMaxHaloLevels> level_halo{};
  int levels = 0;
  HaloMode mode = HaloMode::multi;

  //! Halo of a particle of radius r: that of the smallest level whose halo is >= 2 r + skin.
  KOKKOS_INLINE_FUNCTION double halo_of(double radius, double skin) const {
    if (mode == HaloMode::single) return level_halo[levels - 1];
    const double cut = 2.0 * radius + skin;
    for (int L = 0; L < levels - 1; ++L)
      if (cut <= level_halo[L]) return level_halo[L];
    return level_halo[levels - 1];
  }
  double largest() const { return levels > 0 ? level_halo[levels - 1] : 0.0; }
};

//! Log-spaced halo table over all ranks' particles: `levels` levels (0: one per doubling) between
//! the global smallest and largest 2 r + skin (one collective reduction).
HaloTable make_halo_table(MPI_Comm comm, const Particles& particles, double skin, int levels, HaloMode mode);

struct ExchangeStats {
  int ghosts = 0;                   //!< ghosts held after the last borders()
  int migrated_out = 0;             //!< particles sent away by the last migrate()
  int stages = 0;                   //!< messages per forward communication
  long long forward_bytes = 0;      //!< bytes this rank sends per forward communication
  long long migrations = 0;         //!< migrate() calls
  long long staged_messages = 0;    //!< messages MPI got as host copies (see force_host_staging)
  //! Where the per-step communication (forward() and reverse_forces()) spends its time, summed
  //! over the run (fenced wall-clock seconds), and what it sends. "transfer" is the time in MPI:
  //! the copy and the wait for the partner rank, which a rank ahead of its partner spends waiting
  //! (the ranks' largest minus smallest transfer time bounds that wait from below).
  double pack_seconds = 0.0;        //!< filling the send buffers
  double transfer_seconds = 0.0;    //!< in MPI_Sendrecv
  double unpack_seconds = 0.0;      //!< received values into the ghosts, or added into their owners
  long long step_messages = 0;      //!< forward and reverse messages this rank sent
  long long step_bytes = 0;         //!< their payload, bytes
};

class GhostExchange {
 public:
  explicit GhostExchange(Decomposition decomposition, bool gpu_aware = false);

  const Decomposition& decomposition() const { return decomposition_; }
  MPI_Comm comm() const { return decomposition_.comm(); }
  void set_halos(const HaloTable& halos, double skin);
  const HaloTable& halos() const { return halos_; }
  //! Hands MPI host copies of the buffers even where it could take them as they are: the path
  //! of device memory without gpu_aware, which a host build would otherwise never run (tests).
  void force_host_staging() { host_staged_ = true; }

  //! Drops the ghosts and sends every owned particle outside this subdomain (positions wrapped
  //! into the box) to its owner, with all per-particle data and the records it carries; received
  //! particles and records are appended. Throws std::runtime_error (on every rank) when a
  //! particle ends up more than one subdomain away from its owner.
  void migrate(Particles& particles, const PeriodicBox& box, PairRecords& records);
  //! Appends the ghosts of this subdomain (particles.ghosts() afterwards) and records the send
  //! lists for forward() and reverse_forces().
  void borders(Particles& particles, const PeriodicBox& box);
  //! The send lists of the last borders(), one per exchange stage (host copies): with the owned
  //! particles in their order, what a checkpoint needs to give a restart the same ghosts.
  std::vector<std::vector<int>> send_lists() const;
  //! borders() with the send lists given (a restart on the checkpointed run's decomposition):
  //! the ghosts, their order and the forward/reverse plan are those of the run being continued,
  //! so the restart takes no rebuild and continues bitwise. Throws when the lists do not fit.
  void restore_borders(Particles& particles, const PeriodicBox& box, const std::vector<std::vector<int>>& lists);
  //! What both do: borders() with its send lists selected by the halos (given == null) or given.
  //! Public only because nvcc refuses an extended device lambda in a private member function.
  void exchange_borders(Particles& particles, const PeriodicBox& box, const std::vector<std::vector<int>>* given);

  //! Ghost positions, velocities and angular velocities from their owners.
  void forward(Particles& particles);
  //! Ghost forces and torques added into their owners (ghost entries left as they were).
  void reverse_forces(Particles& particles);
  //! A per-particle count: ghost entries added into their owners.
  void reverse_sum(const IntView& values);

  const ExchangeStats& stats() const { return stats_; }

 private:
  using Buffer = Kokkos::View<double*, MemSpace>;
  struct Stage {
    int dim = 0, send_to = 0, receive_from = 0;
    IntView send_index;  //!< particles (owned or earlier ghosts) sent
    int send_count = 0;
    int first = 0, count = 0;  //!< ghosts received: entries [first, first + count)
    Buffer send_buffer, receive_buffer;
  };

  //! Sends `send_values` doubles of `send` to `to` while receiving from `from` into `receive`
  //! (resized); the receive size comes in a first message. Returns the doubles received.
  int sendrecv(int to, int from, const Buffer& send, int send_values, Buffer& receive, int tag);
  //! The same with a known receive size (forward/reverse communication).
  void sendrecv_known(int to, int from, const Buffer& send, int send_values, const Buffer& receive,
                      int receive_values, int tag);

  Decomposition decomposition_;
  bool host_staged_ = false;  //!< MPI gets host copies: device memory and no gpu_aware (or forced)
  HaloTable halos_;
  double skin_ = 0.0;
  std::vector<Stage> stages_;
  ExchangeStats stats_;
  //! Host staging for MPI when device memory is not host-accessible and MPI is not GPU-aware;
  //! grown as needed and kept, so that the per-step exchanges allocate nothing.
  Kokkos::View<double*, HostSpace> host_send_, host_receive_;
};

}  // namespace polydem::comm
