openmaster_add_tests(link DEPS openmaster_msgs_idl openmaster_ros2_idl CycloneDDS::ddsc)
# The IDL-only interop test (tests/interop) needs the link part; included from here until the
# lead lists it in tests/CMakeLists.txt.
if(NOT TARGET interop_idl_subscriber)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/interop ${PROJECT_BINARY_DIR}/tests/interop)
endif()
# A second master-state source for the two-process tests of issue 18 item 6
# (tests/apps/dds_second_source_test.cpp): built from msg/idl with idlc and the plain CycloneDDS
# C API only, no OpenMaster header or library (a bare DDS peer).
include(${PROJECT_SOURCE_DIR}/cmake/OpenMasterIdl.cmake)
openmaster_idl_library(second_source_idl FILES openmaster_msgs/msg/MasterState.idl)
add_executable(second_master_source second_source/second_master_source.cpp)
target_link_libraries(second_master_source PRIVATE second_source_idl CycloneDDS::ddsc)
target_compile_options(second_master_source PRIVATE ${OPENMASTER_WARNINGS})
