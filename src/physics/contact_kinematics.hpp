#pragma once
//! Internal to the contact loops (contact_forces.cpp, assembly_gather.cpp): the geometry and
//! kinematics of a pair as the device pass, the contact scans and the records compute them.
//! Includes only what contact_forces.hpp includes.
#include "core/box.hpp"
#include "core/particles.hpp"
#include "physics/hertz_mindlin.hpp"

namespace polydem::physics::detail {

//! The geometry and kinematics of pair (i, j) through the minimum image.
KOKKOS_INLINE_FUNCTION bool contact_kinematics(const Particles& p, const PeriodicBox& box, const MinimumImage& image,
                                               int i, int j, ContactKinematics& c) {
  const Vec3 branch = image(load3(p.position, i) - load3(p.position, j));
  const double distance2 = norm2(branch);
  const double radius_sum = p.radius(i) + p.radius(j);
  if (distance2 >= radius_sum * radius_sum) return false;
  c.distance = math::sqrt(distance2);
  c.normal = (1.0 / c.distance) * branch;
  c.overlap = radius_sum - c.distance;
  c.radius_i = p.radius(i);
  c.radius_j = p.radius(j);
  c.effective_radius = c.radius_i * c.radius_j / radius_sum;
  c.effective_mass = p.mass(i) * p.mass(j) / (p.mass(i) + p.mass(j));
  // Streaming velocities plus the affine field's difference across the branch vector.
  c.relative_velocity = load3(p.velocity, i) - load3(p.velocity, j) + box.affine_velocity(branch);
  c.angular_velocity_i = load3(p.angular_velocity, i);
  c.angular_velocity_j = load3(p.angular_velocity, j);
  return true;
}

}  // namespace polydem::physics::detail
