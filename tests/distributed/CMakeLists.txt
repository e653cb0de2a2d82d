# The distributed team's tests (docs/distributed.md). They need neither the
# shared NMPC instances nor SUNDIALS; the DDS ones need cotrack::dds and report
# SKIP (return code 77) where it is not built.
foreach(component in_process_transport windowed_fusion)
  cotrack_add_executable(${component}_test ${component}_test.cpp)
  target_include_directories(${component}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  add_test(NAME ${component} COMMAND ${component}_test)
  set_tests_properties(${component} PROPERTIES TIMEOUT 300)
endforeach()

# Two processes over Cyclone DDS on the loopback interface, in a domain of
# their own (COTRACK_DDS_TEST_DOMAIN); reports SKIP where cotrack::dds is missing.
set(COTRACK_DDS_TEST_DOMAIN 97 CACHE STRING "DDS domain id of the DDS tests")
cotrack_add_executable(dds_two_process_test dds_two_process_test.cpp)
target_include_directories(dds_two_process_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
if(TARGET cotrack::dds)
  target_link_libraries(dds_two_process_test PRIVATE cotrack::dds)
endif()
add_test(NAME dds_two_process COMMAND dds_two_process_test ${COTRACK_DDS_TEST_DOMAIN})
# CYCLONEDDS_URI as well, although the library passes its loopback configuration itself.
set_tests_properties(dds_two_process PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77
  ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/dds/cyclonedds-loopback.xml")
