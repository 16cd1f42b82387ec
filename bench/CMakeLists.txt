# Benchmark programs. The side-by-side comparison with LAMMPS is driven by
# bench/run.sh; this directory only builds the probes it needs.

add_executable(stream_bandwidth stream_bandwidth.cpp)
target_link_libraries(stream_bandwidth PRIVATE OpenMP::OpenMP_CXX)

# The bond kernel alone: scalar reference and AVX-512 kernel timed in the same run.
add_executable(kernel_bench kernel_bench.cpp)
target_include_directories(kernel_bench PRIVATE ${PROJECT_SOURCE_DIR}/core/src ${PROJECT_SOURCE_DIR}/tests/core)
target_link_libraries(kernel_bench PRIVATE peridyn::core)
