#pragma once
//! Particle storage: one owner of every per-particle device array (structure of arrays), plus a
//! plain host-side staging struct used only for input/output, never inside the step loop.
#include <string>
#include <utility>
#include <vector>

#include "core/types.hpp"

namespace polydem {

//! Bits of Particles::flags.
namespace particle_flag {
//! Velocity and angular velocity are prescribed (held at their current value; forces ignored).
constexpr int frozen = 1;
//! Angular velocity is held (torques ignored); translation is free. Isolates sliding from
//! rolling, e.g. in friction tests.
constexpr int fixed_rotation = 2;
}  // namespace particle_flag

//! Host-side copy of the particle state (input files, sample generation, output, tests).
struct HostParticles {
  std::vector<GlobalId> id;
  std::vector<Vec3> position, velocity, angular_velocity, force, torque;
  std::vector<double> radius, mass, inertia;
  std::vector<int> level, flags;

  std::size_t size() const { return id.size(); }
  void resize(std::size_t n);
  //! Append a sphere of given radius and density at rest; mass and moment of inertia follow.
  void add_sphere(GlobalId gid, const Vec3& x, double radius, double density);
  //! Append entry i of `from` (every field).
  void append(const HostParticles& from, std::size_t i);
  //! Afterwards entry k holds what entry order[k] held (order: a permutation of [0, size())).
  //! Field by field, so that it needs one field's worth of extra memory, not a second copy.
  void reorder(const std::vector<std::size_t>& order);
};

class Particles {
 public:
  Particles() = default;
  explicit Particles(int count) { resize(count); }

  //! Owned particles: entries [0, size()). Everything that integrates, reports or writes
  //! particles works on these.
  int size() const { return count_; }
  //! Ghosts (copies of particles owned by other ranks, see comm/ghost_exchange.hpp) follow the
  //! owned ones: entries [size(), with_ghosts()). Only the neighbor search, the pair force loop
  //! and the ghost exchange look at them.
  int ghosts() const { return ghosts_; }
  int with_ghosts() const { return count_ + ghosts_; }
  //! Reallocate to `count` owned particles and no ghosts, keeping the first min(old, new) entries.
  void resize(int count);
  //! Room for `ghosts` ghosts after the owned particles (their contents are left to the caller).
  void resize_ghosts(int ghosts);

  //! Zero force and torque of owned particles and ghosts (ghosts collect pair forces that the
  //! reverse communication returns to their owners).
  void zero_forces();
  //! Zero force and torque of the ghosts only (the step's first sweep clears the owned ones).
  void zero_ghost_forces();

  void copy_from_host(const HostParticles& host);
  HostParticles copy_to_host() const;

  VectorView position, velocity, angular_velocity, force, torque;
  ScalarView radius, mass, inertia;  //!< inertia: moment of inertia about the centre, 2/5 m r^2
  IdView id;                         //!< global id, unique across ranks, stable for a run
  IntView level;                     //!< size level of the hierarchical search
  IntView flags;                     //!< particle_flag bits

 private:
  void reallocate(int entries);
  int count_ = 0;
  int ghosts_ = 0;
};

//! Which endpoint of a pair stores it (its list row, its tangential history) when the two live
//! on different ranks: the smaller sphere, ties broken by the lower global id. Depending only on
//! the pair, never on ranks or levels, it makes every rank agree without talking; the smaller
//! sphere is the one that searches the larger one's grid in the hierarchical method, so its rank
//! has the partner as a ghost.
KOKKOS_INLINE_FUNCTION bool carries_pair(double radius_i, GlobalId id_i, double radius_j, GlobalId id_j) {
  return radius_i < radius_j || (radius_i == radius_j && id_i < id_j);
}

//! Smallest and largest radius of entries [0, count) (one device reduction; (+max, −max) when
//! count is 0).
std::pair<double, double> radius_range(const Particles& particles, int count);

//! Mass and moment of inertia of a solid sphere.
inline double sphere_mass(double radius, double density) {
  return density * 4.0 / 3.0 * 3.14159265358979323846 * radius * radius * radius;
}
inline double sphere_inertia(double radius, double mass) { return 0.4 * mass * radius * radius; }

}  // namespace polydem

namespace polydem {
//! Reorders every per-particle array: afterwards entry i holds what entry order(i) held.
void permute(Particles& particles, const Kokkos::View<int*, MemSpace>& order);
}  // namespace polydem
