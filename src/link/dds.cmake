# DDS transport of the link part: the idlc-generated types (msg/idl) linked privately, so no DDS
# type reaches a public header of openmaster::link.
include(${PROJECT_SOURCE_DIR}/cmake/OpenMasterIdl.cmake)
openmaster_idl_library(openmaster_msgs_idl FILES ${OPENMASTER_IDL_FILES})
