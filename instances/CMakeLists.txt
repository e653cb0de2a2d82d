# The NMPC instantiations that cotrack's own tests, examples and benchmarks share
# (shared_instances.hpp): one translation unit and one static library each, so
# each is compiled once per build, in parallel with the rest, and a target links
# only the ones it uses. Consumers of the installed package never see these.

# cotrack_add_instance(name): cotrack_instance_<name> from tracking_nmpc_<name>.cpp,
# built only when something that is built links it (the asan preset, without
# examples, skips the examples' teams).
function(cotrack_add_instance name)
  add_library(cotrack_instance_${name} STATIC EXCLUDE_FROM_ALL tracking_nmpc_${name}.cpp)
  target_link_libraries(cotrack_instance_${name} PUBLIC cotrack::cotrack PRIVATE cotrack_warnings)
  target_include_directories(cotrack_instance_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
endfunction()

# The tests' teams (also the examples'), the examples' other teams, the benchmarks' other teams.
set(COTRACK_SHARED_INSTANCES one_quadrotor two_quadrotors four_quadrotors eight_quadrotors quad_hex_cv)
set(COTRACK_EXAMPLE_INSTANCES quad_hex one_hexarotor)
set(COTRACK_BENCH_INSTANCES one_quadrotor_cv two_quadrotors_cv two_quadrotors_n10 two_quadrotors_n40)
foreach(name IN LISTS COTRACK_SHARED_INSTANCES COTRACK_EXAMPLE_INSTANCES)
  cotrack_add_instance(${name})
endforeach()

# What the tests may use, and what the benchmarks may; examples link single instances.
add_library(cotrack_shared_instances INTERFACE)
foreach(name IN LISTS COTRACK_SHARED_INSTANCES)
  target_link_libraries(cotrack_shared_instances INTERFACE cotrack_instance_${name})
endforeach()
if(COTRACK_BUILD_BENCHMARKS)
  add_library(cotrack_bench_instances INTERFACE)
  foreach(name IN LISTS COTRACK_BENCH_INSTANCES)
    cotrack_add_instance(${name})
  endforeach()
  foreach(name IN LISTS COTRACK_SHARED_INSTANCES COTRACK_EXAMPLE_INSTANCES COTRACK_BENCH_INSTANCES)
    target_link_libraries(cotrack_bench_instances INTERFACE cotrack_instance_${name})
  endforeach()
endif()
