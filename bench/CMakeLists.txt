# Benchmark programs. The side-by-side comparison with LAMMPS is driven by
# bench/run.sh; this directory only builds the probes it needs.

add_executable(stream_bandwidth stream_bandwidth.cpp)
target_link_libraries(stream_bandwidth PRIVATE OpenMP::OpenMP_CXX)
