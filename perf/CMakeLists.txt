# Benchmarks: built with the project, run by hand (not CTest tests). Results go to RESULTS.md.
# step_loop_bench: the full time step of one process on a tiled packing (perf/gpu_check.sh's
# benchmark; any backend). thread_ceiling: what T host threads reach with no polydem code (item 1 of issue 21);
# sendrecv_bench: what an exchange's copy between two ranks costs (item 2); core_to_core: what
# a line written by the other core costs (no polydem code, no Kokkos).
foreach(bench neighbor_bench force_bench ghost_bench step_loop_bench thread_ceiling sendrecv_bench)
  add_executable(${bench} ${bench}.cpp)
  target_link_libraries(${bench} PRIVATE polydem_lib)
  set_target_properties(${bench} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/perf)
endforeach()
find_package(Threads REQUIRED)
add_executable(core_to_core core_to_core.cpp)
target_link_libraries(core_to_core PRIVATE Threads::Threads)
set_target_properties(core_to_core PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/perf)
