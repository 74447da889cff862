// Shared main for the test executables: Kokkos and MPI live for the whole process.
#include <Kokkos_Core.hpp>
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdlib>

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  // CTest discovers the tests from --gtest_list_tests' stdout: start neither MPI nor Kokkos
  // then, since Kokkos 3.4 prints its OMP_PROC_BIND warning to stdout, and every line of it
  // became a test name that could not run (191 "tests" in a build with 152).
  if (::testing::GTEST_FLAG(list_tests)) return RUN_ALL_TESTS();
  // As the executable does (app/main.cpp): without a binding request, threads stay unbound.
  setenv("OMP_PROC_BIND", "false", 0);
  MPI_Init(&argc, &argv);
  Kokkos::initialize(argc, argv);
  int result = RUN_ALL_TESTS();
  Kokkos::finalize();
  MPI_Finalize();
  return result;
}
