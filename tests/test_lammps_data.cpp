// LAMMPS data files (atom_style sphere): polydem -> file -> polydem round trip, and reading a
// file laid out as LAMMPS's write_data writes it (comments, image flags, Velocities).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include <sys/stat.h>
#include <unistd.h>

#include "io/atomic_file.hpp"
#include "io/lammps_data.hpp"
#include "io/time_series_file.hpp"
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

namespace {

//! The error read_lammps_data gives for a one-atom file whose Atoms line is `atom` (and
//! Velocities line `velocity`, if any); "" when it reads the file.
std::string error_for(const std::string& atom, const std::string& velocity = "") {
  const std::string path = "lammps_strict_test.data";
  {
    std::ofstream f(path);
    f << "title\n\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n" << atom << "\n";
    if (!velocity.empty()) f << "\nVelocities\n\n" << velocity << "\n";
  }
  std::string what;
  try {
    read_lammps_data(path);
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  std::remove(path.c_str());
  return what;
}

}  // namespace

// Issue #19: what the reader used to take silently (an id of 0 or below, text after the
// fields, image flags that are not integers) is refused, naming the file and line.
TEST(LammpsData, RefusesNonPositiveIdsTrailingTextAndBadImageFlags) {
  const std::string at = "lammps_strict_test.data:10: ";
  ASSERT_EQ(error_for("1 1 0.1 1000 0.5 0.5 0.5"), "");
  ASSERT_EQ(error_for("1 1 0.1 1000 0.5 0.5 0.5 0 -1 2"), "");
  ASSERT_EQ(error_for("1 1 0.1 1000 0.5 0.5 0.5 # comment"), "");
  ASSERT_EQ(error_for("1 1 0.1 1000 0.5 0.5 0.5", "1 0 0 0 0 0 0"), "");
  for (const std::string& bad :
       {"0 1 0.1 1000 0.5 0.5 0.5", "-3 1 0.1 1000 0.5 0.5 0.5", "1 1 0.1 1000 0.5 0.5 0.5 junk",
        "1 1 0.1 1000 0.5 0.5 0.5 0 0 0 junk", "1 1 0.1 1000 0.5 0.5 0.5 a b c", "1 1 0.1 1000 0.5 0.5 0.5 0 0",
        "1 1 0.1 1000 0.5 0.5 0.5 0.5 0 0", "1 1 0.1 1000 0.5 0.5 0.5x"}) {
    const std::string what = error_for(bad);
    EXPECT_EQ(what.rfind(at, 0), 0u) << "'" << bad << "': " << (what.empty() ? "accepted" : what);
  }
  const std::string what = error_for("1 1 0.1 1000 0.5 0.5 0.5", "1 0 0 0 0 0 0 junk");
  EXPECT_NE(what.find("lammps_strict_test.data:14: "), std::string::npos) << (what.empty() ? "accepted" : what);
}

TEST(LammpsData, ADirectorySaysSo) {
  const std::string path = "lammps_directory_test.data";
  std::remove(path.c_str());
  ASSERT_EQ(::mkdir(path.c_str(), 0755), 0);
  std::string what;
  try {
    read_lammps_data(path);
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  ::rmdir(path.c_str());
  EXPECT_NE(what.find("'" + path + "' is a directory"), std::string::npos) << what;
}

// Issue #19: every writer's failure carries the OS reason (strerror), naming the file.
namespace {
template <class F>
std::string write_error_of(F&& write) {
  try {
    write();
  } catch (const WriteError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(WriteErrors, CarryTheOsReason) {
  // ENOSPC: /dev/full refuses every write as a full disk does (and, a device, is not removed).
  const char bytes[4] = {1, 2, 3, 4};
  struct stat device {};
  ASSERT_EQ(::stat("/dev/full", &device), 0);
  ASSERT_TRUE(S_ISCHR(device.st_mode)) << "/dev/full is not the character device";
  std::string e = write_error_of([&] { write_whole_file("/dev/full", bytes, sizeof bytes, "shown.h5"); });
  EXPECT_NE(e.find("'shown.h5': No space left on device"), std::string::npos) << e;
  ASSERT_EQ(::stat("/dev/full", &device), 0);
  EXPECT_TRUE(S_ISCHR(device.st_mode)) << "/dev/full was removed";
  // ENOENT: a directory that does not exist, for a text file and for an HDF5 file.
  HostParticles p;
  p.add_sphere(1, Vec3{{0.5, 0.5, 0.5}}, 0.1, 1000.0);
  PeriodicBox box;
  box.length = Vec3{{1.0, 1.0, 1.0}};
  e = write_error_of([&] { write_lammps_data("no_such_dir/final.data", box, p); });
  EXPECT_NE(e.find("no_such_dir/final.data"), std::string::npos) << e;
  EXPECT_NE(e.find("No such file or directory"), std::string::npos) << e;
  TimeSeriesFile series("no_such_dir/series.h5");
  series.append({"step"}, {1.0});
  e = write_error_of([&] { series.write(); });
  EXPECT_NE(e.find("no_such_dir/series.h5"), std::string::npos) << e;
  EXPECT_NE(e.find("No such file or directory"), std::string::npos) << e;
  // ENAMETOOLONG.
  const std::string too_long(300, 'n');
  e = write_error_of([&] { write_lammps_data(too_long + ".data", box, p); });
  EXPECT_NE(e.find("File name too long"), std::string::npos) << e;
  e = write_error_of([&] { create_output_directory(too_long); });
  EXPECT_NE(e.find("File name too long"), std::string::npos) << e;
}
