find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per area; tests/test_main.cpp initialises MPI and Kokkos once per process.
# One thread per test: ctest runs two tests at once on the 2-core CI machine, and oversubscribed
# OpenMP barriers are slow. The determinism test below runs again with 2 threads.
set(POLYDEM_TEST_ENV "OMP_PROC_BIND=false;OMP_NUM_THREADS=1")

function(polydem_test_exe name)
  add_executable(${name} ${name}.cpp test_main.cpp)
  target_link_libraries(${name} PRIVATE polydem_lib GTest::gtest GTest::gmock)
  target_compile_definitions(${name} PRIVATE POLYDEM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

function(polydem_test name)
  polydem_test_exe(${name})
  # PRE_TEST: discover when ctest runs, so a CUDA build links without a GPU present.
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}")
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
polydem_test(test_contact_physics)
polydem_test(test_contact_history)
polydem_test(test_diagnostics)
polydem_test(test_triaxial)
polydem_test(test_neighbor)
polydem_test(test_lammps_peer)
polydem_mpi_test(test_mpi_sample 2)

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

add_test(NAME determinism_two_threads
         COMMAND test_contact_history --gtest_filter=ContactHistory.SameInputSameThreadsSameTrajectoryBitwise)
set_tests_properties(determinism_two_threads PROPERTIES ENVIRONMENT "OMP_PROC_BIND=false;OMP_NUM_THREADS=2"
                     PROCESSORS 2)

add_test(NAME cli_restart COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_restart.sh
                                  $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_restart PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}")

add_test(NAME cli_bad_input COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_bad_input.sh
                                    $<TARGET_FILE:polydem> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_bad_input PROPERTIES ENVIRONMENT "${POLYDEM_TEST_ENV}")
