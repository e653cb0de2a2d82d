# Example programs: the closed-loop experiments of thesis chapter 6 and beyond.
# They share cotrack_examples_common, which compiles each team's NMPC once
# (common/experiment.hpp says why). With SUNDIALS the plant is CVODE by default;
# without it the examples fall back to RK4 (and say so).

cotrack_add_executable(demo demo.cpp)
# The README's "simulate your own team" snippet (plain library use, RK4 plant).
cotrack_add_executable(custom_team custom_team.cpp)

add_library(cotrack_examples_common STATIC
  common/experiment.cpp
  common/experiment_quadrotor.cpp
  common/experiment_two_quadrotors.cpp
  common/experiment_quad_hex.cpp
  common/experiment_hexarotor.cpp)
target_link_libraries(cotrack_examples_common PUBLIC cotrack::cotrack PRIVATE cotrack_warnings)
target_include_directories(cotrack_examples_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
if(TARGET cotrack::sundials)
  target_link_libraries(cotrack_examples_common PRIVATE cotrack::sundials)
endif()

set(COTRACK_EXAMPLES optimal_config_single optimal_config_dual one_vs_two track_moving timing heterogeneous)
foreach(example IN LISTS COTRACK_EXAMPLES)
  if(TARGET cotrack::sundials)
    cotrack_add_executable(${example} ${example}.cpp SUNDIALS)
  else()
    cotrack_add_executable(${example} ${example}.cpp)
  endif()
  target_link_libraries(${example} PRIVATE cotrack_examples_common)
endforeach()

# Shortened runs that assert each experiment's qualitative result (--check
# exits non-zero with a message when it does not hold). A few seconds of
# simulated time each; outputs go to the build tree.
if(COTRACK_BUILD_TESTS)
  set(example_runs
    "optimal_config_single\;optimal_config_single"
    "optimal_config_dual\;optimal_config_dual"
    "one_vs_two\;one_vs_two"
    "track_moving_1\;track_moving\;--agents\;1"
    "track_moving_2\;track_moving\;--agents\;2"
    "timing\;timing"
    "heterogeneous\;heterogeneous")
  foreach(entry IN LISTS example_runs)
    set(args ${entry})
    list(POP_FRONT args name program)
    add_test(NAME example_${name}
      COMMAND ${program} ${args} --short --check --out ${CMAKE_CURRENT_BINARY_DIR}/test_out/${name})
    set_tests_properties(example_${name} PROPERTIES TIMEOUT 300 LABELS examples)
  endforeach()
  add_test(NAME example_custom_team COMMAND custom_team ${CMAKE_CURRENT_BINARY_DIR}/test_out/custom_team)
  set_tests_properties(example_custom_team PROPERTIES TIMEOUT 300 LABELS examples)
endif()
