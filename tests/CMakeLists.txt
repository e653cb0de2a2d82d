# One executable per component: every tests/<component>_test.cpp becomes the
# CTest test <component>. Files ending in _cvode_test.cpp need SUNDIALS and are
# skipped (with a message) where it is missing.
file(GLOB COTRACK_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source IN LISTS COTRACK_TEST_SOURCES)
  get_filename_component(name ${source} NAME_WE)
  string(REGEX REPLACE "_test$" "" component ${name})
  if(name MATCHES "_cvode_test$")
    if(NOT TARGET cotrack::sundials)
      message(STATUS "cotrack: skipping ${name} (needs SUNDIALS)")
      continue()
    endif()
    cotrack_add_executable(${name} ${source} SUNDIALS)
  else()
    cotrack_add_executable(${name} ${source})
  endif()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # The NMPCs the tests share are compiled once (instances/shared_instances.hpp).
  target_link_libraries(${name} PRIVATE cotrack_shared_instances)
  add_test(NAME ${component} COMMAND ${name})
  set_tests_properties(${component} PROPERTIES TIMEOUT 900)
endforeach()

# The recovery test flies the examples' tuning and counts losses of sight as they do.
target_include_directories(target_recovery_test PRIVATE ${PROJECT_SOURCE_DIR}/examples/common)
# So does the field-of-view constraint's closed-loop case.
target_include_directories(nmpc_fov_constraint_test PRIVATE ${PROJECT_SOURCE_DIR}/examples/common)

# Compile-fail tests: each tests/compile_fail/<case>.cpp must NOT compile, and
# the compiler's message must contain the text on its first line after "// expect: ".
file(GLOB COTRACK_FAIL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/*.cpp)
foreach(source IN LISTS COTRACK_FAIL_SOURCES)
  get_filename_component(name ${source} NAME_WE)
  file(STRINGS ${source} expect_line REGEX "^// expect: " LIMIT_COUNT 1)
  string(REGEX REPLACE "^// expect: " "" expected "${expect_line}")
  add_executable(compile_fail_${name} EXCLUDE_FROM_ALL ${source})
  target_link_libraries(compile_fail_${name} PRIVATE cotrack::cotrack)
  add_test(NAME compile_fail_${name}
    COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target compile_fail_${name})
  set_tests_properties(compile_fail_${name} PROPERTIES
    WILL_FAIL FALSE PASS_REGULAR_EXPRESSION "${expected}" TIMEOUT 300)
endforeach()

# The package promise: install into a temporary prefix, then configure, build
# and run a consumer project that only knows find_package(cotrack).
if(COTRACK_INSTALL)
  set(prefix ${CMAKE_BINARY_DIR}/install-test/prefix)
  set(consumer_build ${CMAKE_BINARY_DIR}/install-test/consumer)
  add_test(NAME install_consumer
    COMMAND ${CMAKE_COMMAND}
      -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DBINARY_DIR=${CMAKE_BINARY_DIR}
      -DPREFIX=${prefix} -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/install_consumer
      -DCONSUMER_BUILD=${consumer_build}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer/run.cmake)
  set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)
endif()

# The README, checked (tests/readme/): readme_snippet extracts the ```cpp block
# under "Using it" (the one after the marker comment) at build time, compiles it
# as written with our warnings, and runs it; it links the quadrotor-hexarotor
# NMPC that instances/ compiles anyway, whose extern declaration is included
# from the command line, so the test does not instantiate the solver again.
# docs_links checks that every link and every file path in the Markdown files
# names a file of the repository.
set(readme_snippet_source ${CMAKE_CURRENT_BINARY_DIR}/readme/readme_snippet.cpp)
add_custom_command(OUTPUT ${readme_snippet_source}
  COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md -DOUTPUT=${readme_snippet_source}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/readme/extract_snippet.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/README.md ${CMAKE_CURRENT_SOURCE_DIR}/readme/extract_snippet.cmake
  COMMENT "Extracting the README's snippet")
cotrack_add_executable(readme_snippet ${readme_snippet_source})
target_link_libraries(readme_snippet PRIVATE cotrack_instance_quad_hex_cv)
target_compile_options(readme_snippet PRIVATE -include shared_instances.hpp)
add_test(NAME readme_snippet
  COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${CMAKE_BINARY_DIR} -DPROGRAM=$<TARGET_FILE:readme_snippet>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/readme/run_snippet.cmake)
set_tests_properties(readme_snippet PROPERTIES TIMEOUT 600)
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_Interpreter_FOUND)
  add_test(NAME docs_links
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/readme/check_links.py ${PROJECT_SOURCE_DIR})
else()
  message(STATUS "cotrack: skipping docs_links (needs Python 3)")
endif()

# The 3D replay page (viewer/, docs/viewer.md) in headless Chromium, on CSVs of
# real example runs (data/viewer/README.md). Exit 77 and a SKIP line without
# node, Chromium or viewer/node_modules (scripts/install-viewer-deps.sh installs
# them). Not in the sanitizer build: it runs no C++ code.
if(NOT COTRACK_SANITIZE)
  set(viewer_data ${CMAKE_CURRENT_SOURCE_DIR}/data/viewer)
  add_test(NAME viewer_replay
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.sh viewer_test.mjs ${CMAKE_SOURCE_DIR}/viewer
      ${viewer_data}/optimal_config_dual_fov35_short.csv::fov=35 ${viewer_data}/track_moving_2_short.csv
      ${viewer_data}/one_vs_two_short.csv)
  set_tests_properties(viewer_replay PROPERTIES LABELS viewer SKIP_RETURN_CODE 77 TIMEOUT 300)
  # The page's ellipsoid and CSV logic in node alone (no browser needed).
  add_test(NAME viewer_page_logic
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.sh page_logic_test.mjs ${CMAKE_SOURCE_DIR}/viewer)
  set_tests_properties(viewer_page_logic PROPERTIES LABELS viewer SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
# The examples' writer of those columns (examples/common/experiment.hpp).
if(COTRACK_BUILD_EXAMPLES)
  cotrack_add_executable(viewer_columns_test viewer/viewer_columns_test.cpp)
  target_include_directories(viewer_columns_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(viewer_columns_test PRIVATE cotrack_examples_common)
  add_test(NAME viewer_columns COMMAND viewer_columns_test)
  set_tests_properties(viewer_columns PROPERTIES LABELS viewer TIMEOUT 300)
endif()
add_subdirectory(distributed)
