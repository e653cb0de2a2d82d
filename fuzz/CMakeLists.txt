# libFuzzer targets (docs/fuzzing.md), built by the fuzz preset with clang. Each
# also becomes a short CTest run from its seed corpus (label fuzz), writing the
# inputs it finds to a corpus in the build tree, never to the repository.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "COTRACK_FUZZ needs clang (libFuzzer); configure with the fuzz preset")
endif()

set(COTRACK_FUZZ_SECONDS 30 CACHE STRING "Seconds each fuzz target runs in its CTest")

# cotrack_add_fuzzer(name runs seed_dir...): fuzz/<name>.cpp as a libFuzzer
# program and the CTest <name>_short: from the seeds, the first `runs` inputs of
# seed 1 (reproducible, so CI cannot fail by chance), within COTRACK_FUZZ_SECONDS.
function(cotrack_add_fuzzer name runs)
  cotrack_add_executable(${name} ${name}.cpp)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_test(NAME ${name}_short
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:${name}> ${COTRACK_FUZZ_SECONDS}
            ${CMAKE_CURRENT_BINARY_DIR}/${name}_work ${ARGN})
  set_tests_properties(${name}_short PROPERTIES LABELS fuzz TIMEOUT 600 ENVIRONMENT FUZZ_RUNS=${runs})
endfunction()

cotrack_add_fuzzer(nmpc_step_fuzzer 60 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/nmpc_step)
target_link_libraries(nmpc_step_fuzzer PRIVATE cotrack_instance_one_quadrotor)
cotrack_add_fuzzer(qp_file_fuzzer 2000 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/qp_file ${PROJECT_SOURCE_DIR}/tests/data/qp)
