# Benchmarks: built with the project, run by hand (not CTest tests). Results go to RESULTS.md.
add_executable(neighbor_bench neighbor_bench.cpp)
target_link_libraries(neighbor_bench PRIVATE polydem_lib)
set_target_properties(neighbor_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/perf)

add_executable(force_bench force_bench.cpp)
target_link_libraries(force_bench PRIVATE polydem_lib)
set_target_properties(force_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/perf)

add_executable(ghost_bench ghost_bench.cpp)
target_link_libraries(ghost_bench PRIVATE polydem_lib)
set_target_properties(ghost_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/perf)

# Full time step of one process on a tiled packing (perf/gpu_check.sh's benchmark; any backend).
add_executable(step_loop_bench step_loop_bench.cpp)
target_link_libraries(step_loop_bench PRIVATE polydem_lib)
set_target_properties(step_loop_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/perf)
