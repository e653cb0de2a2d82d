# The mission campaign (docs/campaign.md): randomised closed-loop missions on the
# teams whose NMPC instances/ compiles anyway, one mission loop per team in its
# own file so that they compile in parallel. It reuses the examples' tuning
# (examples/common/tuning.hpp, header only).
find_package(Threads REQUIRED)
cotrack_add_executable(campaign campaign.cpp mission.cpp mission_one_quadrotor.cpp mission_two_quadrotors.cpp
                       mission_four_quadrotors.cpp mission_quad_hex.cpp)
target_include_directories(campaign PRIVATE ${PROJECT_SOURCE_DIR}/examples/common)
target_link_libraries(campaign PRIVATE Threads::Threads cotrack_instance_one_quadrotor cotrack_instance_two_quadrotors
                      cotrack_instance_four_quadrotors cotrack_instance_quad_hex)

if(COTRACK_BUILD_TESTS)
  # 100 short missions with the zero-tolerance checks: no crash, no non-finite
  # command, no bound violation, every bad input answered by its status, and
  # no true distance below d_min: the NMPC plans with the campaign's 0.1 m
  # back-off (without it the drawn model mismatch took seed 1's short missions
  # up to 3.2 cm below d_min; docs/campaign.md).
  add_test(NAME campaign_short
    COMMAND campaign --missions 100 --short --check --threads 2
            --out ${CMAKE_CURRENT_BINARY_DIR}/test_out/campaign)
  set_tests_properties(campaign_short PROPERTIES TIMEOUT 600 LABELS campaign FIXTURES_SETUP campaign_short_csv)
  # failures.py reads campaign_short's CSV: every mission counted in its "all" row.
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_Interpreter_FOUND)
    add_test(NAME campaign_failures_table
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/failures.py ${CMAKE_CURRENT_BINARY_DIR}/test_out/campaign)
    set_tests_properties(campaign_failures_table PROPERTIES LABELS campaign FIXTURES_REQUIRED campaign_short_csv
                         PASS_REGULAR_EXPRESSION "\nall +100 [^\n]*\n")
  endif()
  # Each zero-tolerance check must be able to fail: a fault planted in 2 of 6
  # one-second missions (campaign --fault) must be counted in the summary and
  # fail the result at campaign_short's settings; the crashing kinds must not
  # take the campaign down (the summary is printed only once every mission is
  # back). The planted obstacle is 0.3 m deep.
  set(fault_counts "throw\;crashes=2 " "abort\;crashes=2 " "segfault\;crashes=2 "
                   "nonfinite\;crashes=0 nonfinite=[1-9]" "bound\;crashes=0 nonfinite=0 bound_violations=[1-9]"
                   "distance\;crashes=0 nonfinite=0 bound_violations=0 distance_violations=2 "
                   "unanswered\;crashes=0 nonfinite=0 bound_violations=0 [^\n]*injections_unanswered=2 ")
  foreach(entry IN LISTS fault_counts)
    list(GET entry 0 fault)
    list(GET entry 1 counted)
    add_test(NAME campaign_catches_${fault}
      COMMAND campaign --missions 6 --duration 1 --check --threads 2 --fault ${fault}
              --out ${CMAKE_CURRENT_BINARY_DIR}/test_out/campaign_${fault})
    set_tests_properties(campaign_catches_${fault} PROPERTIES TIMEOUT 300 LABELS campaign
                         PASS_REGULAR_EXPRESSION "summary: missions=6 ${counted}[^\n]*\nresult: fail")
  endforeach()
endif()
