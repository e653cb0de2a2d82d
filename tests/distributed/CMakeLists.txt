# The distributed team's tests (docs/distributed.md). They need neither the
# shared NMPC instances nor SUNDIALS; the DDS ones need cotrack::dds and report
# SKIP (return code 77) where it is not built.
foreach(component in_process_transport windowed_fusion)
  cotrack_add_executable(${component}_test ${component}_test.cpp)
  target_include_directories(${component}_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  add_test(NAME ${component} COMMAND ${component}_test)
  set_tests_properties(${component} PROPERTIES TIMEOUT 300)
endforeach()
