# Every benchmarks/<name>_bench.cpp is a Google Benchmark executable bench_<name>.
file(GLOB COTRACK_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source IN LISTS COTRACK_BENCH_SOURCES)
  get_filename_component(name ${source} NAME_WE)
  string(REGEX REPLACE "_bench$" "" base ${name})
  cotrack_add_executable(bench_${base} ${source})
  target_link_libraries(bench_${base} PRIVATE benchmark::benchmark_main)
endforeach()
# The NMPCs bench_nmpc times, each compiled once in its own translation unit
# (instances/shared_instances.hpp) instead of nine in one file.
target_link_libraries(bench_nmpc PRIVATE cotrack_bench_instances)
cotrack_add_executable(qp_solve qp_solve.cpp)
# Fixed-step closed loop for callgrind (instruction counts per control step).
cotrack_add_executable(nmpc_profile nmpc_profile.cpp)
target_link_libraries(nmpc_profile PRIVATE cotrack_bench_instances)
# One-way plan and measurement latency of cotrack::dds over loopback (docs/distributed.md).
if(TARGET cotrack::dds)
  cotrack_add_executable(dds_latency dds_latency.cpp)
  target_link_libraries(dds_latency PRIVATE cotrack::dds)
endif()
