# Every benchmarks/<name>_bench.cpp is a Google Benchmark executable bench_<name>.
file(GLOB COTRACK_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source IN LISTS COTRACK_BENCH_SOURCES)
  get_filename_component(name ${source} NAME_WE)
  string(REGEX REPLACE "_bench$" "" base ${name})
  cotrack_add_executable(bench_${base} ${source})
  target_link_libraries(bench_${base} PRIVATE benchmark::benchmark_main)
endforeach()
cotrack_add_executable(qp_solve qp_solve.cpp)
# Fixed-step closed loop for callgrind (instruction counts per control step).
cotrack_add_executable(nmpc_profile nmpc_profile.cpp)
