// LAMMPS data files (atom_style sphere): polydem -> file -> polydem round trip, and reading a
// file laid out as LAMMPS's write_data writes it (comments, image flags, Velocities).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "io/lammps_data.hpp"
#include "protocol/sample.hpp"

using namespace polydem;
using namespace polydem::app;

TEST(LammpsData, RoundTripIsExact) {
  SampleConfig s;
  s.psd = "log-linear";
  s.size_ratio = 10.0;
  s.d_max = 2e-3;
  s.particles = 300;
  s.seed = 11;
  GeneratedSample g = generate_random_cloud(s, 2650.0);
  for (std::size_t i = 0; i < g.particles.size(); ++i) {
    g.particles.velocity[i] = Vec3{{0.1 * i, -1e-3, 3.0}};
    g.particles.angular_velocity[i] = Vec3{{1.0, 2.0, -0.25 * i}};
  }
  const std::string path = "roundtrip_test.data";
  write_lammps_data(path, g.box, g.particles);
  const LammpsData back = read_lammps_data(path);
  ASSERT_EQ(back.particles.size(), g.particles.size());
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(back.box.lo[d], g.box.lo[d]);
    EXPECT_EQ(back.box.length[d], g.box.length[d]);
  }
  for (std::size_t i = 0; i < g.particles.size(); ++i) {
    EXPECT_EQ(back.particles.id[i], g.particles.id[i]);
    EXPECT_EQ(back.particles.radius[i], g.particles.radius[i]);
    EXPECT_NEAR(back.particles.mass[i], g.particles.mass[i], 1e-15 * g.particles.mass[i]);
    for (int d = 0; d < 3; ++d) {
      EXPECT_EQ(back.particles.position[i][d], g.particles.position[i][d]);
      EXPECT_EQ(back.particles.velocity[i][d], g.particles.velocity[i][d]);
      EXPECT_EQ(back.particles.angular_velocity[i][d], g.particles.angular_velocity[i][d]);
    }
  }
  std::remove(path.c_str());
}

TEST(LammpsData, ReadsWriteDataLayoutWithImagesAndComments) {
  const std::string path = "lammps_layout_test.data";
  {
    std::ofstream f(path);
    f << "LAMMPS data file via write_data, version 29 Sep 2021, timestep = 0\n\n"
         "2 atoms\n1 atom types\n\n"
         "0 1 xlo xhi\n0 2 ylo yhi\n-1 1 zlo zhi\n\n"
         "Atoms # sphere\n\n"
         "7 1 0.2 2500 0.5 1.5 0.0 1 0 -1\n"
         "3 1 0.1 1000 0.25 0.25 0.5 0 0 0\n\n"
         "Velocities\n\n"
         "3 1 2 3 4 5 6\n"
         "7 0 0 0 0 0 -1\n";
  }
  const LammpsData d = read_lammps_data(path);
  ASSERT_EQ(d.particles.size(), 2u);
  EXPECT_EQ(d.particles.id[0], 7);
  EXPECT_DOUBLE_EQ(d.particles.radius[0], 0.1);
  EXPECT_DOUBLE_EQ(d.particles.mass[0], 2500.0 * 4.0 / 3.0 * M_PI * 1e-3);
  // image flags are unwrapped then wrapped back: (0.5 + 1, 1.5, 0 - 2) -> (0.5, 1.5, 0)
  EXPECT_NEAR(d.particles.position[0][0], 0.5, 1e-15);
  EXPECT_NEAR(d.particles.position[0][2], 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(d.particles.velocity[1][2], 3.0);
  EXPECT_DOUBLE_EQ(d.particles.angular_velocity[1][0], 4.0);
  EXPECT_DOUBLE_EQ(d.particles.angular_velocity[0][2], -1.0);
  EXPECT_DOUBLE_EQ(d.box.length[2], 2.0);
  std::remove(path.c_str());
}

TEST(LammpsData, MalformedFilesNameFileAndLine) {
  const std::string path = "lammps_bad_test.data";
  {
    std::ofstream f(path);
    f << "title\n\n3 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n"
         "1 1 0.1 1000 0.5 0.5 0.5\n2 1 0.1 1000 0.2 0.2\n";
  }
  try {
    read_lammps_data(path);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":11"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
}
