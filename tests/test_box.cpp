// Periodic box: wrapping, minimum image and the affine remap under deformation, against hand values.
#include <gtest/gtest.h>

#include <cmath>

#include "core/box.hpp"

using namespace polydem;

namespace {
PeriodicBox make_box() {
  PeriodicBox box;
  box.lo = Vec3{{-1.0, 0.0, 2.0}};
  box.length = Vec3{{2.0, 3.0, 0.5}};
  return box;
}
}  // namespace

TEST(Box, WrapMapsIntoPrimaryImage) {
  const PeriodicBox box = make_box();
  const Vec3 w = box.wrap(Vec3{{1.5, -0.5, 3.3}});
  EXPECT_NEAR(w[0], -0.5, 1e-15);
  EXPECT_NEAR(w[1], 2.5, 1e-15);
  EXPECT_NEAR(w[2], 2.3, 1e-14);
  // Points many periods away and exactly on the upper face.
  EXPECT_NEAR(box.wrap_coordinate(-1.0 + 7 * 2.0 + 0.25, 0), -0.75, 1e-13);
  EXPECT_DOUBLE_EQ(box.wrap_coordinate(1.0, 0), -1.0);  // hi maps to lo
  for (double x : {-1e-17, 3.0 - 1e-16, 3.0, 1e3 + 1e-9}) {
    const double y = box.wrap_coordinate(x, 1);
    EXPECT_GE(y, 0.0);
    EXPECT_LT(y, 3.0);
  }
}

TEST(Box, MinimumImageIsShortest) {
  const PeriodicBox box = make_box();
  const Vec3 d = box.minimum_image(Vec3{{1.9, -2.0, 0.3}});
  EXPECT_NEAR(d[0], -0.1, 1e-15);
  EXPECT_NEAR(d[1], 1.0, 1e-15);
  EXPECT_NEAR(d[2], -0.2, 1e-15);
  // Brute force over images: no image is shorter.
  for (double dx = -1.4; dx <= 1.4; dx += 0.07) {
    const Vec3 r = box.minimum_image(Vec3{{dx, 0.0, 0.0}});
    for (int k = -2; k <= 2; ++k) EXPECT_LE(std::fabs(r[0]), std::fabs(dx + 2.0 * k) + 1e-15);
  }
}

TEST(Box, DeformationKeepsCentreAndScalesExponentially) {
  PeriodicBox box = make_box();
  box.strain_rate = Vec3{{-0.1, 0.05, 0.0}};
  const double dt = 0.01;
  PeriodicBox b = box;
  for (int s = 0; s < 100; ++s) b = deformed(b, dt);
  for (int d = 0; d < 3; ++d) {
    EXPECT_NEAR(b.length[d], box.length[d] * std::exp(box.strain_rate[d] * 1.0), 1e-13);
    EXPECT_NEAR(b.centre(d), box.centre(d), 1e-14);
  }
}

TEST(Box, AffineRemapPreservesFractionalCoordinates) {
  PeriodicBox before = make_box();
  before.strain_rate = Vec3{{0.3, -0.2, 0.1}};
  const PeriodicBox after = deformed(before, 0.5);
  VectorView x("x", 3);
  auto h = Kokkos::create_mirror_view(x);
  const double pts[3][3] = {{-1.0, 0.0, 2.0}, {0.0, 1.5, 2.25}, {0.9, 2.9, 2.45}};
  for (int i = 0; i < 3; ++i)
    for (int d = 0; d < 3; ++d) h(i, d) = pts[i][d];
  Kokkos::deep_copy(x, h);
  remap_positions_affine(before, after, x, 3);
  Kokkos::deep_copy(h, x);
  for (int i = 0; i < 3; ++i)
    for (int d = 0; d < 3; ++d) {
      const double frac_before = (pts[i][d] - before.lo[d]) / before.length[d];
      const double frac_after = (h(i, d) - after.lo[d]) / after.length[d];
      EXPECT_NEAR(frac_before, frac_after, 1e-14);
    }
  // Separations scale by exactly the stretch: the affine field.
  for (int d = 0; d < 3; ++d)
    EXPECT_NEAR(h(1, d) - h(0, d), (pts[1][d] - pts[0][d]) * after.length[d] / before.length[d], 1e-14);
}
