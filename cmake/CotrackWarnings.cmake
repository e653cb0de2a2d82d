# Warnings and sanitizers for cotrack's own targets only: nothing here is
# attached to the cotrack INTERFACE target, so consumers never inherit -Werror.

option(COTRACK_WERROR "Treat warnings as errors in cotrack's own targets" ON)
option(COTRACK_SANITIZE "Build cotrack's own targets with AddressSanitizer and UBSan" OFF)
# Off by default so binaries run on any x86-64; the bench preset turns it on. Build
# every translation unit that shares Eigen types with the same -march.
option(COTRACK_NATIVE "Build cotrack's own targets with -march=native" OFF)

add_library(cotrack_warnings INTERFACE)
target_compile_options(cotrack_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${COTRACK_WERROR}>:-Werror>)
if(COTRACK_NATIVE)
  target_compile_options(cotrack_warnings INTERFACE -march=native)
endif()
if(COTRACK_SANITIZE)
  target_compile_options(cotrack_warnings INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(cotrack_warnings INTERFACE -fsanitize=address,undefined)
endif()
# COTRACK_FUZZ (fuzz/, clang only): every own target is instrumented for
# libFuzzer's coverage and built with ASan and UBSan, so that the NMPC instance
# the fuzz targets link is explored and checked as well.
if(COTRACK_FUZZ)
  target_compile_options(cotrack_warnings INTERFACE
    -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(cotrack_warnings INTERFACE -fsanitize=address,undefined)
endif()

# cotrack_add_executable(name source... [SUNDIALS]): one of our own programs,
# linked to cotrack (and cotrack::sundials when asked and available).
function(cotrack_add_executable name)
  cmake_parse_arguments(ARG "SUNDIALS" "" "" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE cotrack::cotrack cotrack_warnings)
  if(ARG_SUNDIALS)
    target_link_libraries(${name} PRIVATE cotrack::sundials)
  endif()
endfunction()
