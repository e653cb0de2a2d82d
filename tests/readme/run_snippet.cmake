# The CTest readme_snippet: brings the snippet's program up to date (so a
# README edit that no longer compiles fails here, not just in the build), then
# runs it and passes on its exit status.
# Usage: cmake -DBINARY_DIR=<build dir> -DPROGRAM=<readme_snippet executable> -P run_snippet.cmake
cmake_minimum_required(VERSION 3.25)
execute_process(COMMAND ${CMAKE_COMMAND} --build ${BINARY_DIR} --target readme_snippet RESULT_VARIABLE built)
if(NOT built EQUAL 0)
  message(FATAL_ERROR "readme_snippet: the README's snippet does not compile (see above)")
endif()
execute_process(COMMAND ${PROGRAM} RESULT_VARIABLE ran)
if(NOT ran EQUAL 0)
  message(FATAL_ERROR "readme_snippet: the program exited with ${ran}")
endif()
