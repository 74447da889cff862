// Under mpirun -np 2: every rank generates the same sample from the same seed (bitwise), which
// the domain decomposition relies on when ranks build their share of a generated sample.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstring>

#include "protocol/sample.hpp"

using namespace polydem::app;

TEST(MpiSample, SameSeedSameSampleOnEveryRank) {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  SampleConfig s;
  s.psd = "linear";
  s.size_ratio = 4.0;
  s.d_max = 1e-3;
  s.particles = 800;
  s.seed = 5;
  const GeneratedSample g = generate_random_cloud(s, 2650.0);
  // FNV-1a hash of every coordinate and radius.
  std::uint64_t hash = 1469598103934665603ULL;
  auto mix = [&hash](double v) {
    unsigned char b[8];
    std::memcpy(b, &v, 8);
    for (unsigned char c : b) hash = (hash ^ c) * 1099511628211ULL;
  };
  for (std::size_t i = 0; i < g.particles.size(); ++i) {
    for (int d = 0; d < 3; ++d) mix(g.particles.position[i][d]);
    mix(g.particles.radius[i]);
  }
  std::uint64_t lo = 0, hi = 0;
  MPI_Allreduce(&hash, &lo, 1, MPI_UINT64_T, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(&hash, &hi, 1, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_EQ(lo, hi);
  EXPECT_GE(size, 1);
}
