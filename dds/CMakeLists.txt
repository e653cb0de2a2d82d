# cotrack::dds: the distributed team's transport over Eclipse Cyclone DDS
# (include/cotrack/dds/dds_transport.hpp). Compiled, unlike the header-only
# core: it links Cyclone's C library and the types idlc generates from
# cotrack_msgs.idl. Every participant it creates uses the loopback-only
# configuration cyclonedds-loopback.xml, compiled in.
enable_language(C)

set(generated ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${generated})
add_custom_command(
  OUTPUT ${generated}/cotrack_msgs.c ${generated}/cotrack_msgs.h
  COMMAND ${COTRACK_IDLC} -x final -o ${generated} ${CMAKE_CURRENT_SOURCE_DIR}/cotrack_msgs.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cotrack_msgs.idl
  COMMENT "idlc: generating the DDS types of cotrack_msgs.idl")

# The configuration as a C++ string literal, so that no run-time file path can
# point a participant at another network.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds-loopback.xml COTRACK_DDS_LOOPBACK_XML)
configure_file(loopback_config.hpp.in ${generated}/loopback_config.hpp @ONLY)

add_library(cotrack_dds STATIC dds_transport.cpp ${generated}/cotrack_msgs.c)
add_library(cotrack::dds ALIAS cotrack_dds)
set_target_properties(cotrack_dds PROPERTIES EXPORT_NAME dds POSITION_INDEPENDENT_CODE ON)
target_include_directories(cotrack_dds PRIVATE ${generated})
target_link_libraries(cotrack_dds PUBLIC cotrack::cotrack PRIVATE CycloneDDS::ddsc)
target_compile_definitions(cotrack_dds INTERFACE COTRACK_HAS_DDS=1)
if(TARGET cotrack_warnings)
  target_link_libraries(cotrack_dds PRIVATE $<BUILD_INTERFACE:cotrack_warnings>)
endif()
