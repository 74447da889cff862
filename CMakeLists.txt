cmake_minimum_required(VERSION 3.18)

# polydem: DEM for highly polydisperse granular media on Kokkos (OpenMP or CUDA from one source).
set(POLYDEM_BACKEND "openmp" CACHE STRING "Kokkos backend when polydem builds its own Kokkos: openmp | cuda")
set_property(CACHE POLYDEM_BACKEND PROPERTY STRINGS openmp cuda)
set(POLYDEM_KOKKOS_PREFIX "${CMAKE_BINARY_DIR}/_kokkos/install" CACHE PATH
    "Where polydem installs the Kokkos it builds when find_package(Kokkos) finds none")

# A CUDA build of Kokkos 3.x compiles everything through nvcc_wrapper, so the compiler must be
# known before project(): build Kokkos first and take its wrapper, unless the user brings a Kokkos.
if(POLYDEM_BACKEND STREQUAL "cuda" AND NOT Kokkos_ROOT AND NOT DEFINED ENV{Kokkos_ROOT}
   AND NOT CMAKE_CXX_COMPILER)
  execute_process(COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/bootstrap_kokkos.sh cuda
                          ${POLYDEM_KOKKOS_PREFIX} RESULT_VARIABLE _kk_rc)
  if(NOT _kk_rc EQUAL 0)
    message(FATAL_ERROR "building Kokkos (cuda, scripts/bootstrap_kokkos.sh) failed")
  endif()
  set(CMAKE_CXX_COMPILER "${POLYDEM_KOKKOS_PREFIX}/bin/nvcc_wrapper" CACHE FILEPATH "" FORCE)
  set(Kokkos_ROOT "${POLYDEM_KOKKOS_PREFIX}")
endif()

project(polydem VERSION 0.1.0 LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# Host code generation (GCC and Clang; a CUDA build leaves the host flags to nvcc_wrapper).
# POLYDEM_HOST_ARCH: the -march the code is built for; "native" (default) uses the building
# machine's instruction set (AVX2/AVX-512 where present: the contact law runs as a vector loop,
# physics/lane_pass.cpp). Set it to e.g. x86-64-v3, or to "" for the compiler's default,
# when the binaries run on other machines than the one that builds them.
# Always: -ffp-contract=off, so that no multiply-add is fused behind the source's back: vector
# and scalar code, and builds for different -march, do the same IEEE operations (the host force
# pass's lanes give the device pass's bits, tests/test_contact_history.cpp); -fno-math-errno and -fno-trapping-math, which change no value (sqrt of a negative is
# never taken, no floating-point trap is enabled) but let GCC turn the contact law's selects
# into vector code.
set(POLYDEM_HOST_ARCH "native" CACHE STRING "-march for host code (empty: the compiler's default)")
if(NOT CMAKE_CXX_COMPILER MATCHES "nvcc_wrapper" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-ffp-contract=off -fno-math-errno -fno-trapping-math)
  if(POLYDEM_HOST_ARCH)
    add_compile_options(-march=${POLYDEM_HOST_ARCH})
  endif()
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

include(PolydemKokkos)   # a user's Kokkos (>= 3.4), else one built by scripts/bootstrap_kokkos.sh

find_package(MPI REQUIRED COMPONENTS CXX)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(tomlplusplus 3 CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
# FindHDF5 probes its C bindings with the C compiler; HDF5_PREFER_PARALLEL picks h5pcc (MPI-IO).
enable_language(C)
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "polydem needs parallel HDF5 (Debian: libhdf5-openmpi-dev); found a serial one")
endif()

# ---------------------------------------------------------------------------------------------
# libpolydem: everything but main(); the executable, the tests and the benchmarks link it.
# Listed floor by floor, bottom up (README, Layout; tests/check_layering.sh keeps the includes so).
add_library(polydem_lib
  src/core/box.cpp
  src/core/particles.cpp
  src/core/pair_records.cpp
  src/core/grouping.cpp
  src/core/integrator.cpp
  src/neighbor/size_levels.cpp
  src/neighbor/cell_grid.cpp
  src/neighbor/stencil.cpp
  src/neighbor/cross_level_lists.cpp
  src/neighbor/multi_level_search.cpp
  src/neighbor/brute_force_search.cpp
  src/neighbor/neighbor_search.cpp
  src/neighbor/rebuild_criterion.cpp
  src/comm/decomposition.cpp
  src/comm/ghost_exchange.cpp
  src/comm/distribute.cpp
  src/physics/contact_forces.cpp
  src/physics/lane_pass.cpp
  src/physics/assembly_gather.cpp
  src/physics/assembly_serial.cpp
  src/physics/assembly_lanes.cpp
  src/physics/assembly_blocks.cpp
  src/physics/restitution.cpp
  src/physics/contact_statistics.cpp
  src/run/simulation.cpp
  src/run/contact_module.cpp
  src/io/lammps_data.cpp
  src/io/atomic_file.cpp
  src/io/dump_output.cpp
  src/io/hdf5_io.cpp
  src/io/hdf5_snapshot.cpp
  src/io/checkpoint.cpp
  src/io/checkpoint_writer.cpp
  src/io/checkpoint_restore.cpp
  src/io/checkpoint_distribute.cpp
  src/io/time_series_file.cpp
  src/analysis/thermo.cpp
  src/analysis/progress.cpp
  src/analysis/diagnostics.cpp
  src/analysis/distributions.cpp
  src/protocol/sample.cpp
  src/protocol/stress_servo_module.cpp
  src/protocol/triaxial_module.cpp
  src/app/input_reader.cpp
  src/app/config.cpp
  src/app/cli.cpp
  src/app/driver.cpp
  src/app/deck_record.cpp
  src/app/run_checks.cpp
  src/app/run_directory.cpp
  src/app/signals.cpp
  src/app/exit_status.cpp
)
set_target_properties(polydem_lib PROPERTIES OUTPUT_NAME polydem)
target_include_directories(polydem_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(polydem_lib PUBLIC Kokkos::kokkos MPI::MPI_CXX Eigen3::Eigen
                                         tomlplusplus::tomlplusplus CLI11::CLI11)
target_link_libraries(polydem_lib PRIVATE HDF5::HDF5)  # parallel HDF5 (MPI-IO), snapshots and checkpoints
# A generated header, not a -D string: nvcc_wrapper mangles quoted definitions.
configure_file(src/app/version.hpp.in ${CMAKE_BINARY_DIR}/generated/app/version.hpp @ONLY)
target_include_directories(polydem_lib PUBLIC ${CMAKE_BINARY_DIR}/generated)
target_compile_definitions(polydem_lib PUBLIC TOML_EXCEPTIONS=1)
if(CMAKE_CXX_COMPILER MATCHES "nvcc_wrapper")
  # Pure host code (toml++ and CLI11 do not parse under nvcc): nvcc_wrapper hands these files
  # straight to the host compiler.
  set_source_files_properties(src/app/input_reader.cpp src/app/cli.cpp PROPERTIES COMPILE_OPTIONS --host-only)
  # A __host__ __device__ function calling a __host__ one cannot run on the GPU, yet nvcc only
  # warns (#20011): an error here, in the library and in everything built on it (perf, tests).
  target_compile_options(polydem_lib PUBLIC "SHELL:-Xcudafe --diag_error=20011")
else()
  target_compile_options(polydem_lib PRIVATE -Wall -Wextra)
endif()

add_executable(polydem src/app/main.cpp)
target_link_libraries(polydem PRIVATE polydem_lib)
set_target_properties(polydem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

option(POLYDEM_TESTS "Build the test suite" ON)
if(POLYDEM_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

add_subdirectory(perf)
