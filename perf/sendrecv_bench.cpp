// What one forward or reverse exchange's copy costs between two ranks on this machine (issue 21,
// item 2): MPI_Sendrecv of a message of each size, both ranks at once, as the ghost exchange does,
// 1000 times; rank 0 prints microseconds per exchange and GB/s each way. No polydem code.
//
//   mpirun -np 2 build/perf/sendrecv_bench [BYTES ...]     (default 280000 360000 728000)
#include <mpi.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  if (ranks != 2) {
    if (rank == 0) std::fprintf(stderr, "sendrecv_bench: run on 2 ranks\n");
    MPI_Finalize();
    return 2;
  }
  std::vector<long> sizes;
  for (int a = 1; a < argc; ++a) sizes.push_back(std::atol(argv[a]));
  if (sizes.empty()) sizes = {280000, 360000, 728000};
  constexpr int kRepeats = 1000;
  for (const long bytes : sizes) {
    const int n = static_cast<int>(bytes / 8);
    std::vector<double> send(static_cast<std::size_t>(n), 1.0), receive(static_cast<std::size_t>(n), 0.0);
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    for (int k = 0; k < kRepeats; ++k)
      MPI_Sendrecv(send.data(), n, MPI_DOUBLE, 1 - rank, 1, receive.data(), n, MPI_DOUBLE, 1 - rank, 1, MPI_COMM_WORLD,
                   MPI_STATUS_IGNORE);
    const double seconds = MPI_Wtime() - t0;
    if (rank == 0)
      std::printf("%ld bytes: %.1f us per exchange, %.2f GB/s each way\n", 8L * n, 1e6 * seconds / kRepeats,
                  8.0 * n * kRepeats / seconds / 1e9);
  }
  MPI_Finalize();
  return 0;
}
