cmake_minimum_required(VERSION 3.25)
project(cotrack VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++20 cooperative target tracking with nonlinear MPC")

# Tests, examples, benchmarks and install rules default to ON only when cotrack
# is the top-level project; a consumer using add_subdirectory gets the target alone.
set(COTRACK_IS_TOP_LEVEL ${PROJECT_IS_TOP_LEVEL})
option(COTRACK_BUILD_TESTS "Build the cotrack test suite" ${COTRACK_IS_TOP_LEVEL})
option(COTRACK_BUILD_EXAMPLES "Build the cotrack example programs" ${COTRACK_IS_TOP_LEVEL})
option(COTRACK_BUILD_BENCHMARKS "Build the Google Benchmark microbenchmarks" ${COTRACK_IS_TOP_LEVEL})
option(COTRACK_INSTALL "Generate install rules and the exported package" ${COTRACK_IS_TOP_LEVEL})

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(cotrack INTERFACE)
add_library(cotrack::cotrack ALIAS cotrack)
target_compile_features(cotrack INTERFACE cxx_std_20)
target_include_directories(cotrack INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(cotrack INTERFACE Eigen3::Eigen)

# Optional CVODE plant (integrate/cvode.hpp): only this target needs SUNDIALS.
find_package(SUNDIALS 6.4 QUIET CONFIG)
if(SUNDIALS_FOUND)
  add_library(cotrack_sundials INTERFACE)
  add_library(cotrack::sundials ALIAS cotrack_sundials)
  set_target_properties(cotrack_sundials PROPERTIES EXPORT_NAME sundials)
  target_link_libraries(cotrack_sundials INTERFACE cotrack
    SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
    SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared)
  target_compile_definitions(cotrack_sundials INTERFACE COTRACK_HAS_SUNDIALS=1)
  message(STATUS "cotrack: SUNDIALS ${SUNDIALS_VERSION} found, cotrack::sundials available")
else()
  message(STATUS "cotrack: SUNDIALS not found, cotrack::sundials (CVODE plant) disabled")
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

if(COTRACK_BUILD_TESTS OR COTRACK_BUILD_EXAMPLES OR COTRACK_BUILD_BENCHMARKS)
  include(CotrackWarnings)
  add_subdirectory(instances)
endif()

if(COTRACK_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(COTRACK_BUILD_EXAMPLES)
  add_subdirectory(examples)
  add_subdirectory(tools)
endif()
if(COTRACK_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(benchmarks)
  else()
    message(STATUS "cotrack: Google Benchmark not found, benchmarks disabled")
  endif()
endif()

if(COTRACK_INSTALL)
  include(CMakePackageConfigHelpers)
  set(COTRACK_CMAKE_DIR ${CMAKE_INSTALL_DATADIR}/cmake/cotrack)
  install(DIRECTORY include/cotrack DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(COTRACK_EXPORTED cotrack)
  if(TARGET cotrack_sundials)
    list(APPEND COTRACK_EXPORTED cotrack_sundials)
  endif()
  install(TARGETS ${COTRACK_EXPORTED} EXPORT cotrackTargets)
  install(EXPORT cotrackTargets NAMESPACE cotrack:: DESTINATION ${COTRACK_CMAKE_DIR})
  configure_package_config_file(cmake/cotrackConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/cotrackConfig.cmake
    INSTALL_DESTINATION ${COTRACK_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/cotrackConfigVersion.cmake
    COMPATIBILITY SameMajorVersion ARCH_INDEPENDENT)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/cotrackConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/cotrackConfigVersion.cmake
          DESTINATION ${COTRACK_CMAKE_DIR})
endif()
