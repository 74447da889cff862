#include "core/particles.hpp"

#include <stdexcept>

namespace polydem {

void HostParticles::resize(std::size_t n) {
  id.resize(n);
  position.resize(n);
  velocity.resize(n);
  angular_velocity.resize(n);
  force.resize(n);
  torque.resize(n);
  radius.resize(n);
  mass.resize(n);
  inertia.resize(n);
  level.resize(n);
  flags.resize(n);
}

void HostParticles::add_sphere(GlobalId gid, const Vec3& x, double r, double density) {
  const Vec3 zero{{0.0, 0.0, 0.0}};
  id.push_back(gid);
  position.push_back(x);
  velocity.push_back(zero);
  angular_velocity.push_back(zero);
  force.push_back(zero);
  torque.push_back(zero);
  radius.push_back(r);
  const double m = sphere_mass(r, density);
  mass.push_back(m);
  inertia.push_back(sphere_inertia(r, m));
  level.push_back(0);
  flags.push_back(0);
}

void HostParticles::append(const HostParticles& from, std::size_t i) {
  id.push_back(from.id[i]);
  position.push_back(from.position[i]);
  velocity.push_back(from.velocity[i]);
  angular_velocity.push_back(from.angular_velocity[i]);
  force.push_back(from.force[i]);
  torque.push_back(from.torque[i]);
  radius.push_back(from.radius[i]);
  mass.push_back(from.mass[i]);
  inertia.push_back(from.inertia[i]);
  level.push_back(from.level[i]);
  flags.push_back(from.flags[i]);
}

namespace {
template <class T>
void reorder_field(std::vector<T>& field, const std::vector<std::size_t>& order) {
  std::vector<T> out(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) out[k] = field[order[k]];
  field.swap(out);
}
}  // namespace

void HostParticles::reorder(const std::vector<std::size_t>& order) {
  if (order.size() != size()) throw std::invalid_argument("HostParticles::reorder: the order must cover every entry");
  reorder_field(id, order);
  for (auto* v : {&position, &velocity, &angular_velocity, &force, &torque}) reorder_field(*v, order);
  for (auto* v : {&radius, &mass, &inertia}) reorder_field(*v, order);
  reorder_field(level, order);
  reorder_field(flags, order);
}

std::pair<double, double> radius_range(const Particles& particles, int count) {
  const ScalarView radius = particles.radius;
  using Reducer = Kokkos::MinMax<double>;
  Reducer::value_type range;
  Kokkos::parallel_reduce(
      "polydem::radius_range", Kokkos::RangePolicy<ExecSpace>(0, count),
      KOKKOS_LAMBDA(const int i, Reducer::value_type& r) {
        r.min_val = math::fmin(r.min_val, radius(i));
        r.max_val = math::fmax(r.max_val, radius(i));
      },
      Reducer(range));
  return {range.min_val, range.max_val};
}

void Particles::resize(int count) {
  reallocate(count);
  count_ = count;
  ghosts_ = 0;
}

void Particles::resize_ghosts(int ghosts) {
  if (ghosts != ghosts_) reallocate(count_ + ghosts);
  ghosts_ = ghosts;
}

void Particles::reallocate(int count) {
  // View labels name the physics so that Kokkos tools' memory reports read naturally.
  if (position.size() == 0) {
    position = VectorView("position", count);
    velocity = VectorView("velocity", count);
    angular_velocity = VectorView("angular_velocity", count);
    force = VectorView("force", count);
    torque = VectorView("torque", count);
    radius = ScalarView("radius", count);
    mass = ScalarView("mass", count);
    inertia = ScalarView("inertia", count);
    id = IdView("id", count);
    level = IntView("level", count);
    flags = IntView("flags", count);
  } else {
    Kokkos::resize(position, count);
    Kokkos::resize(velocity, count);
    Kokkos::resize(angular_velocity, count);
    Kokkos::resize(force, count);
    Kokkos::resize(torque, count);
    Kokkos::resize(radius, count);
    Kokkos::resize(mass, count);
    Kokkos::resize(inertia, count);
    Kokkos::resize(id, count);
    Kokkos::resize(level, count);
    Kokkos::resize(flags, count);
  }
}

namespace {
void zero_rows(const VectorView& force, const VectorView& torque, int begin, int end) {
  if (end <= begin) return;
  const VectorView f = force, t = torque;
  Kokkos::parallel_for(
      "polydem::zero_forces", Kokkos::RangePolicy<ExecSpace>(begin, end), KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) {
          f(i, d) = 0.0;
          t(i, d) = 0.0;
        }
      });
}
}  // namespace

void Particles::zero_forces() { zero_rows(force, torque, 0, count_ + ghosts_); }

void Particles::zero_ghost_forces() { zero_rows(force, torque, count_, count_ + ghosts_); }

namespace {
template <class DeviceView, class Value>
void upload_vector(const DeviceView& dev, const std::vector<Value>& src) {
  auto h = Kokkos::create_mirror_view(dev);
  for (std::size_t i = 0; i < src.size(); ++i)
    for (int d = 0; d < 3; ++d) h(i, d) = src[i][d];
  Kokkos::deep_copy(dev, h);
}
template <class DeviceView, class Value>
void upload_scalar(const DeviceView& dev, const std::vector<Value>& src) {
  auto h = Kokkos::create_mirror_view(dev);
  for (std::size_t i = 0; i < src.size(); ++i) h(i) = src[i];
  Kokkos::deep_copy(dev, h);
}
template <class DeviceView>
void download_vector(const DeviceView& dev, std::vector<Vec3>& dst) {
  auto h = Kokkos::create_mirror_view_and_copy(HostSpace(), dev);
  for (std::size_t i = 0; i < dst.size(); ++i)
    for (int d = 0; d < 3; ++d) dst[i][d] = h(i, d);
}
template <class DeviceView, class Value>
void download_scalar(const DeviceView& dev, std::vector<Value>& dst) {
  auto h = Kokkos::create_mirror_view_and_copy(HostSpace(), dev);
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i] = h(i);
}
}  // namespace

void Particles::copy_from_host(const HostParticles& host) {
  resize(static_cast<int>(host.size()));
  upload_vector(position, host.position);
  upload_vector(velocity, host.velocity);
  upload_vector(angular_velocity, host.angular_velocity);
  upload_vector(force, host.force);
  upload_vector(torque, host.torque);
  upload_scalar(radius, host.radius);
  upload_scalar(mass, host.mass);
  upload_scalar(inertia, host.inertia);
  upload_scalar(id, host.id);
  upload_scalar(level, host.level);
  upload_scalar(flags, host.flags);
}

HostParticles Particles::copy_to_host() const {
  HostParticles host;
  host.resize(static_cast<std::size_t>(count_));
  download_vector(position, host.position);
  download_vector(velocity, host.velocity);
  download_vector(angular_velocity, host.angular_velocity);
  download_vector(force, host.force);
  download_vector(torque, host.torque);
  download_scalar(radius, host.radius);
  download_scalar(mass, host.mass);
  download_scalar(inertia, host.inertia);
  download_scalar(id, host.id);
  download_scalar(level, host.level);
  download_scalar(flags, host.flags);
  return host;
}

}  // namespace polydem

namespace polydem {

namespace {
// Separate overloads for vector and scalar fields: nvcc rejects lambdas that first capture
// inside an `if constexpr` branch.
void gather_rows(VectorView& view, const Kokkos::View<int*, MemSpace>& order) {
  VectorView in = view, out(view.label(), view.extent(0));
  Kokkos::parallel_for(
      "polydem::permute", Kokkos::RangePolicy<ExecSpace>(0, static_cast<int>(in.extent(0))),
      KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) out(i, d) = in(order(i), d);
      });
  view = out;
}
template <class Scalar>
void gather_rows(Kokkos::View<Scalar*, MemSpace>& view, const Kokkos::View<int*, MemSpace>& order) {
  Kokkos::View<Scalar*, MemSpace> in = view, out(view.label(), view.extent(0));
  Kokkos::parallel_for(
      "polydem::permute", Kokkos::RangePolicy<ExecSpace>(0, static_cast<int>(in.extent(0))),
      KOKKOS_LAMBDA(const int i) { out(i) = in(order(i)); });
  view = out;
}
}  // namespace

void permute(Particles& p, const Kokkos::View<int*, MemSpace>& order) {
  // Ghosts are dropped before a reorder (the exchange appends them again afterwards).
  if (p.ghosts() != 0 || static_cast<int>(order.extent(0)) != p.size())
    throw std::logic_error("permute: the order must cover the owned particles, with no ghosts present");
  gather_rows(p.position, order);
  gather_rows(p.velocity, order);
  gather_rows(p.angular_velocity, order);
  gather_rows(p.force, order);
  gather_rows(p.torque, order);
  gather_rows(p.radius, order);
  gather_rows(p.mass, order);
  gather_rows(p.inertia, order);
  gather_rows(p.id, order);
  gather_rows(p.level, order);
  gather_rows(p.flags, order);
}

}  // namespace polydem
