#pragma once
//! Basic types shared by every module: the execution and memory spaces chosen once, the
//! particle-array View types, and small 3-vector helpers usable on host and device.
#include <Kokkos_Core.hpp>
#include <cmath>
#include <cstdint>

namespace polydem {

using ExecSpace = Kokkos::DefaultExecutionSpace;
using MemSpace = ExecSpace::memory_space;
using HostSpace = Kokkos::HostSpace;

using GlobalId = std::int64_t;

//! Per-particle arrays, structure of arrays. A vector field is an (n, 3) View in the device's
//! natural layout (LayoutRight on CPU: x, y, z of one particle adjacent; LayoutLeft on CUDA:
//! coalesced per component).
using VectorView = Kokkos::View<double* [3], MemSpace>;
using ScalarView = Kokkos::View<double*, MemSpace>;
using IdView = Kokkos::View<GlobalId*, MemSpace>;
using IntView = Kokkos::View<int*, MemSpace>;

using Vec3 = Kokkos::Array<double, 3>;

//! Math usable in kernels on every backend and on Kokkos 3.4 and 4.x alike (the Kokkos:: math
//! functions moved namespace between them; the C library's are device functions under CUDA).
namespace math {
KOKKOS_INLINE_FUNCTION double floor(double x) { return ::floor(x); }
KOKKOS_INLINE_FUNCTION double sqrt(double x) { return ::sqrt(x); }
KOKKOS_INLINE_FUNCTION double fabs(double x) { return ::fabs(x); }
KOKKOS_INLINE_FUNCTION double fmin(double a, double b) { return a < b ? a : b; }
KOKKOS_INLINE_FUNCTION double fmax(double a, double b) { return a > b ? a : b; }
}  // namespace math

KOKKOS_INLINE_FUNCTION double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
KOKKOS_INLINE_FUNCTION Vec3 cross(const Vec3& a, const Vec3& b) {
  return Vec3{{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}};
}
KOKKOS_INLINE_FUNCTION Vec3 operator+(const Vec3& a, const Vec3& b) {
  return Vec3{{a[0] + b[0], a[1] + b[1], a[2] + b[2]}};
}
KOKKOS_INLINE_FUNCTION Vec3 operator-(const Vec3& a, const Vec3& b) {
  return Vec3{{a[0] - b[0], a[1] - b[1], a[2] - b[2]}};
}
KOKKOS_INLINE_FUNCTION Vec3 operator*(double s, const Vec3& a) {
  return Vec3{{s * a[0], s * a[1], s * a[2]}};
}
KOKKOS_INLINE_FUNCTION double norm2(const Vec3& a) { return dot(a, a); }

template <class View>
KOKKOS_INLINE_FUNCTION Vec3 load3(const View& v, int i) {
  return Vec3{{v(i, 0), v(i, 1), v(i, 2)}};
}
template <class View>
KOKKOS_INLINE_FUNCTION void store3(const View& v, int i, const Vec3& a) {
  v(i, 0) = a[0];
  v(i, 1) = a[1];
  v(i, 2) = a[2];
}

}  // namespace polydem
