find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per area; tests/test_main.cpp initialises MPI and Kokkos once per process.
# One thread per test: ctest runs two tests at once on the 2-core CI machine, and oversubscribed
# OpenMP barriers are slow. The determinism test below runs again with 2 threads.
# POLYDEM_TEST_THREADS (first, so that it survives a list cut short) lets
# TestHarness.CtestCasesRunOnTheThreadCountTheySet check that the thread count arrived.
set(POLYDEM_TEST_ENV "POLYDEM_TEST_THREADS=1;OMP_PROC_BIND=false;OMP_NUM_THREADS=1")

# OFF: the test executables are left out of the default build target and compiled only when
# asked for (cmake --build ... --target test_integrator). `make cuda` uses this: see Makefile.
option(POLYDEM_TESTS_IN_ALL "Compile every test executable as part of the default build target" ON)
if(POLYDEM_TESTS_IN_ALL)
  set(_polydem_test_exclude "")
else()
  set(_polydem_test_exclude EXCLUDE_FROM_ALL)
endif()

# The shared main, compiled once for all test executables rather than once in each: it includes
# Kokkos_Core.hpp, about 4 s a copy with g++ and 12 to 26 s with nvcc_wrapper (measured).
add_library(polydem_test_main OBJECT ${_polydem_test_exclude} test_main.cpp)
target_link_libraries(polydem_test_main PRIVATE polydem_lib GTest::gtest)

function(polydem_test_exe name)
  add_executable(${name} ${_polydem_test_exclude} ${name}.cpp)
  target_link_libraries(${name} PRIVATE polydem_test_main polydem_lib GTest::gtest GTest::gmock)
  target_compile_definitions(${name} PRIVATE POLYDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

function(polydem_test name)
  polydem_test_exe(${name})
  # PRE_TEST: discover when ctest runs, so a CUDA build links without a GPU present.
  # No PROPERTIES ENVIRONMENT here: gtest_discover_tests flattens a list-valued property
  # (CMake issues 17812, 23120), so "A;B" reached the tests as ENVIRONMENT A alone; without
  # OMP_NUM_THREADS=1 every test ran 2 OpenMP threads, 4 spinning threads on 2 cores under
  # ctest -j2, and the long tests ran 10-20x slower. polydem_test_env.cmake sets it after discovery.
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60)
  set_property(GLOBAL APPEND PROPERTY POLYDEM_GTEST_TARGETS ${name})
endfunction()

# A test binary run as one CTest test under mpirun with NP ranks.
function(polydem_mpi_test name np)
  polydem_test_exe(${name})
  add_test(NAME ${name}_np${np}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe --allow-run-as-root
                   ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${name}> ${MPIEXEC_POSTFLAGS})
  set_tests_properties(${name}_np${np} PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1"
                       PROCESSORS ${np})
endfunction()

polydem_test(test_input_reader)
polydem_test(test_config)
polydem_test(test_box)
polydem_test(test_integrator)
polydem_test(test_lammps_data)
polydem_test(test_sample)
polydem_test(test_run_checks)
polydem_test(test_contact_physics)
polydem_test(test_contact_history)
polydem_test(test_rolling)
polydem_test(test_diagnostics)
polydem_test(test_triaxial)
polydem_test(test_neighbor)
polydem_test(test_lammps_peer)
polydem_test(test_progress)
polydem_mpi_test(test_mpi_sample 2)
# Domain decomposition: the same binary at 1, 2, 3 and 4 ranks (3 x 1 x 1: distinct lower and
# upper neighbours, the two-message path of the exchange).
polydem_test_exe(test_mpi_domain)
foreach(np 1 2 3 4)
  add_test(NAME test_mpi_domain_np${np}
           COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} --oversubscribe --allow-run-as-root
                   ${MPIEXEC_PREFLAGS} $<TARGET_FILE:test_mpi_domain> ${MPIEXEC_POSTFLAGS})
  set_tests_properties(test_mpi_domain_np${np} PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1"
                       PROCESSORS ${np} TIMEOUT 600)
endforeach()

# Snapshots and checkpoints: the tests read the files back with the HDF5 C API themselves.
polydem_test(test_snapshot)
polydem_test(test_checkpoint)
polydem_mpi_test(test_mpi_snapshot 2)
foreach(t test_snapshot test_checkpoint test_mpi_snapshot)
  target_link_libraries(${t} PRIVATE HDF5::HDF5)
endforeach()

# The Python checks use Debian's interpreter, where apt puts python3-h5py and python3-matplotlib
# (a python3 earlier on PATH, e.g. pyenv's, does not see them). Exit 77 = skipped.
find_program(POLYDEM_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT POLYDEM_SYSTEM_PYTHON)
  find_program(POLYDEM_SYSTEM_PYTHON python3)
endif()
set(POLYDEM_SNAPSHOT_FIXTURE_DIR ${CMAKE_CURRENT_BINARY_DIR}/snapshot_series)
add_test(NAME snapshot_series_fixture
         COMMAND test_snapshot --gtest_filter=Snapshot.SeriesForExternalReaders)
set_tests_properties(snapshot_series_fixture PROPERTIES FIXTURES_SETUP snapshot_series
                     ENVIRONMENT "${POLYDEM_TEST_ENV};POLYDEM_SNAPSHOT_DIR=${POLYDEM_SNAPSHOT_FIXTURE_DIR}")
add_test(NAME snapshot_h5py_xdmf
         COMMAND ${POLYDEM_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/check_snapshot.py ${POLYDEM_SNAPSHOT_FIXTURE_DIR})
set_tests_properties(snapshot_h5py_xdmf PROPERTIES FIXTURES_REQUIRED snapshot_series SKIP_RETURN_CODE 77)
add_test(NAME plot_script
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_plot.sh $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/plot_run ${POLYDEM_SYSTEM_PYTHON})
set_tests_properties(plot_script PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" SKIP_RETURN_CODE 77)

add_test(NAME coordination_script
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_coordination.sh $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR}
                 ${POLYDEM_SYSTEM_PYTHON})
set_tests_properties(coordination_script PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" SKIP_RETURN_CODE 77)

add_test(NAME determinism_two_threads
         COMMAND test_contact_history
                 --gtest_filter=ContactHistory.SameInputSameThreadsSameTrajectoryBitwise:ContactForces.BlocksAssembly*)
set_tests_properties(determinism_two_threads PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=2"
                     PROCESSORS 2)

# What a GPU runs, on two OpenMP threads (the binning's and the list fills' atomics race for
# real, the gather's rows run side by side): the gather assembly against the host passes, bit for
# bit, and every search's list against the host-side brute-force oracle. The ghost exchange's
# device packing and its host-staged MPI path are in test_mpi_domain.
add_test(NAME device_paths_two_threads_gather
         COMMAND test_contact_history --gtest_filter=ContactHistory.SerialAndGatherAssemblyGiveTheSameBits)
add_test(NAME device_paths_two_threads_neighbor COMMAND test_neighbor --gtest_filter=*BruteForcePairSet*)
set_tests_properties(device_paths_two_threads_gather device_paths_two_threads_neighbor PROPERTIES
                     ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=2" PROCESSORS 2)

add_test(NAME cli_mpi_ranks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_mpi_ranks.sh
         $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
set_tests_properties(cli_mpi_ranks PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1" PROCESSORS 2
                     TIMEOUT 300)
add_test(NAME cli_mpi_restart COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_mpi_restart.sh
         $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
set_tests_properties(cli_mpi_restart PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1" PROCESSORS 2
                     TIMEOUT 600)
add_test(NAME cli_mpi_triaxial COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_mpi_triaxial.sh
         $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
set_tests_properties(cli_mpi_triaxial PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1" PROCESSORS 2
                     TIMEOUT 600)
add_test(NAME cli_restart COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_restart.sh
                                  $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_restart PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}")

# The fault campaign, short for CI (2 SIGKILLs per rank count); by hand: FAULT_KILLS=50.
add_test(NAME fault_campaign COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fault_campaign.sh
         $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
set_tests_properties(fault_campaign PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1;FAULT_KILLS=2"
                     PROCESSORS 2 TIMEOUT 900)
add_test(NAME cli_step_zero COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_step_zero.sh
         $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_step_zero PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1" TIMEOUT 300)
add_test(NAME cli_bad_input COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_bad_input.sh
                                    $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_bad_input PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}")
add_test(NAME cli_exit_status COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_exit_status.sh
                                      $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_exit_status PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" TIMEOUT 600)
add_test(NAME cli_progress COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_progress.sh
                                   $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_progress PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" TIMEOUT 600)
add_test(NAME cli_mpi_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_mpi_errors.sh
         $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
set_tests_properties(cli_mpi_errors PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=1" PROCESSORS 2
                     TIMEOUT 300)

# A run directory belongs to one run: run.toml, --overwrite, the restart's identity and deck checks.
add_test(NAME cli_run_directory COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_run_directory.sh
                                        $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_run_directory PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}")

# The start's checks before any write, the same under --check (one part on 3 ranks), and the
# sample's warnings.
add_test(NAME cli_preflight COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_preflight.sh
                                    $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
set_tests_properties(cli_preflight PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" PROCESSORS 2)

# Issue #19: a directory as the data file, a damaged newest checkpoint (the intact ones named),
# the OS reason in write errors.
add_test(NAME cli_io_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_io_errors.sh
                                    $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_io_errors PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" TIMEOUT 300)

# Fault injection: a full disk (a file size limit, ulimit -f) during the time series, snapshot
# and checkpoint writes, on 1 and 2 ranks: a clean error, no crash, no temporary files, the state
# saved, the last intact checkpoint restartable.
add_test(NAME fault_full_disk COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fault_full_disk.sh
                                      $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR} ${MPIEXEC_EXECUTABLE})
set_tests_properties(fault_full_disk PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" PROCESSORS 2 TIMEOUT 300)

# The environment of the discovered gtest cases. A TEST_INCLUDE_FILES entry runs after the
# discovery scripts that gtest_discover_tests appended before it, where each target's list of
# discovered names is in <target>_TESTS; set_tests_properties there takes the list value intact.
get_property(_gtest_targets GLOBAL PROPERTY POLYDEM_GTEST_TARGETS)
set(_env_script "")
foreach(t ${_gtest_targets})
  string(APPEND _env_script "if(${t}_TESTS)\n  set_tests_properties(\${${t}_TESTS} PROPERTIES ENVIRONMENT \"${POLYDEM_TEST_ENV}\")\nendif()\n")
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/polydem_test_env.cmake "${_env_script}")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/polydem_test_env.cmake)

# Headless ParaView render of the snapshot fixture series (XDMF reader, sphere glyphs scaled by the
# radius, PNG checked for content). Skipped (77) without pvpython/pvbatch: ParaView is not installed
# by scripts/install_packages.sh; see tests/check_pvpython.sh for the Debian packages.
add_test(NAME snapshot_paraview_render
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_pvpython.sh ${POLYDEM_SNAPSHOT_FIXTURE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/paraview_render)
set_tests_properties(snapshot_paraview_render PROPERTIES FIXTURES_REQUIRED snapshot_series
                     SKIP_RETURN_CODE 77 TIMEOUT 180)
# scripts/plot.py --series (Figures 9-11, 14, 15) on synthetic runs with a real run's thermo.csv columns.
add_test(NAME plot_series_script
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_series_plot.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/plot_series ${POLYDEM_SYSTEM_PYTHON} $<TARGET_FILE:polydem>)
set_tests_properties(plot_series_script PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}" SKIP_RETURN_CODE 77)

# The floors of src/ (README, Layout): includes point downwards only, every header says what it holds.
add_test(NAME source_layering COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.sh ${PROJECT_SOURCE_DIR}/src)
