# Example programs: the closed-loop experiments of thesis chapter 6 and beyond.
# Each links the team libraries it flies (common/experiment.hpp says why), and
# those link the team's NMPC from instances/. With SUNDIALS the plant is CVODE by default;
# without it the examples fall back to RK4 (and say so).

cotrack_add_executable(demo demo.cpp)
# The README's "simulate your own team" snippet (plain library use, RK4 plant).
# The file is the README's code as a user writes it; here it is built against
# the quadrotor-plus-hexarotor NMPC that instances/ compiles anyway (the header
# declaring it extern is included from the command line), which saves two
# CPU-minutes. install_consumer builds an NMPC header-only, as users do.
cotrack_add_executable(custom_team custom_team.cpp)
target_link_libraries(custom_team PRIVATE cotrack_instance_quad_hex)
target_compile_options(custom_team PRIVATE -include shared_instances.hpp)

add_library(cotrack_examples_common STATIC common/experiment.cpp)
target_link_libraries(cotrack_examples_common PUBLIC cotrack::cotrack PRIVATE cotrack_warnings)
target_include_directories(cotrack_examples_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# One library per team: its closed loops (experiment_<team>.cpp) on its NMPC
# from instances/. A program links the teams it names in run<...>().
set(example_teams "quadrotor\;one_quadrotor" "two_quadrotors\;two_quadrotors" "quad_hex\;quad_hex"
                  "hexarotor\;one_hexarotor")
foreach(entry IN LISTS example_teams)
  list(GET entry 0 team)
  list(GET entry 1 instance)
  add_library(cotrack_example_team_${team} STATIC common/experiment_${team}.cpp)
  target_link_libraries(cotrack_example_team_${team} PUBLIC cotrack_examples_common cotrack_instance_${instance}
                        PRIVATE cotrack_warnings)
  if(TARGET cotrack::sundials)
    target_link_libraries(cotrack_example_team_${team} PRIVATE cotrack::sundials)
  endif()
endforeach()

# Each program and the teams it flies.
set(COTRACK_EXAMPLES
  "optimal_config_single\;quadrotor"
  "optimal_config_dual\;two_quadrotors"
  "one_vs_two\;quadrotor\;two_quadrotors"
  "track_moving\;quadrotor\;two_quadrotors"
  "track_random\;quadrotor\;two_quadrotors"
  "timing\;quadrotor\;two_quadrotors"
  "heterogeneous\;quad_hex\;quadrotor\;hexarotor")
foreach(entry IN LISTS COTRACK_EXAMPLES)
  set(teams ${entry})
  list(POP_FRONT teams example)
  if(TARGET cotrack::sundials)
    cotrack_add_executable(${example} ${example}.cpp SUNDIALS)
  else()
    cotrack_add_executable(${example} ${example}.cpp)
  endif()
  foreach(team IN LISTS teams)
    target_link_libraries(${example} PRIVATE cotrack_example_team_${team})
  endforeach()
endforeach()

# Shortened runs that assert each experiment's qualitative result (--check
# exits non-zero with a message when it does not hold); outputs go to the build
# tree. The chapter-6 targets of issue 21 with the examples' one camera: the
# single quadrotor within 0.2 m above the target from 15 s on, the pair back
# after 4 of 4 pushes with |ray dot| <= 0.2 (the full 80 s), ratio_1_over_2 and
# static d/c >= 10, and track_moving over its full 60 s (the dash at 49 s
# included) with every loss regained and the target in view >= 98 % of the time.
if(COTRACK_BUILD_TESTS)
  set(example_runs
    "optimal_config_single\;optimal_config_single"
    "optimal_config_dual\;optimal_config_dual"
    "one_vs_two\;one_vs_two"
    "track_moving_1\;track_moving\;--agents\;1\;--duration\;60"
    "track_moving_2\;track_moving\;--agents\;2\;--duration\;60"
    "track_random\;track_random"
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
