openmaster_add_tests(link DEPS openmaster_msgs_idl CycloneDDS::ddsc)
# The IDL-only interop test (tests/interop) needs the link part; included from here until the
# lead lists it in tests/CMakeLists.txt.
if(NOT TARGET interop_idl_subscriber)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/interop ${PROJECT_BINARY_DIR}/tests/interop)
endif()
