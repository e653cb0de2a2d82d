# Writes the C++ block of README.md that follows the marker line
#   <!-- readme_snippet: compiled and run as the CTest readme_snippet -->
# to OUTPUT, as it stands, preceded by a #line directive so that compiler
# messages name README.md and its line numbers. Fails if the marker or the
# block is missing. Nothing is added to the code: it must be a whole program.
# Usage: cmake -DREADME=<README.md> -DOUTPUT=<file.cpp> -P extract_snippet.cmake
cmake_minimum_required(VERSION 3.25)
if(NOT README OR NOT OUTPUT)
  message(FATAL_ERROR "extract_snippet.cmake: pass -DREADME=... and -DOUTPUT=...")
endif()
file(READ "${README}" text)
set(marker "<!-- readme_snippet: compiled and run as the CTest readme_snippet -->\n")
string(FIND "${text}" "${marker}" at)
if(at EQUAL -1)
  message(FATAL_ERROR "${README}: the marker line is missing:\n  ${marker}")
endif()
string(LENGTH "${marker}" marker_length)
math(EXPR after "${at} + ${marker_length}")
string(SUBSTRING "${text}" ${after} -1 rest)
set(fence "```cpp\n")
string(FIND "${rest}" "${fence}" open)
string(SUBSTRING "${rest}" 0 ${open} between)
if(NOT open EQUAL 0 AND NOT between MATCHES "^[ \t\n]*$")
  message(FATAL_ERROR "${README}: a ```cpp block must follow the readme_snippet marker")
endif()
string(LENGTH "${fence}" fence_length)
math(EXPR body_at "${open} + ${fence_length}")
string(SUBSTRING "${rest}" ${body_at} -1 rest)
string(FIND "${rest}" "\n```\n" close)
if(close EQUAL -1)
  message(FATAL_ERROR "${README}: the readme_snippet block has no closing ```")
endif()
math(EXPR close "${close} + 1")
string(SUBSTRING "${rest}" 0 ${close} code)
# The block's first line number: one more than the newlines before it.
math(EXPR prefix_length "${after} + ${body_at}")
string(SUBSTRING "${text}" 0 ${prefix_length} prefix)
string(REGEX REPLACE "[^\n]" "" newlines "${prefix}")
string(LENGTH "${newlines}" first_line)
math(EXPR first_line "${first_line} + 1")
# Written only when it changed, so an edit elsewhere in the README does not
# recompile the snippet.
file(WRITE "${OUTPUT}.tmp" "#line ${first_line} \"${README}\"\n${code}")
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
