# End-to-end tests of the `openmaster` commands: they run the built executable.
add_executable(test_apps sim_command_test.cpp sim_inject_test.cpp sim_ui_test.cpp dds_session_test.cpp
                         sides_ui_test.cpp sides_test.cpp)
target_link_libraries(test_apps PRIVATE openmaster_test_support openmaster_analysis GTest::gtest
                      nlohmann_json::nlohmann_json)
target_compile_definitions(test_apps PRIVATE
  OPENMASTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  OPENMASTER_BINARY_DIR="${CMAKE_BINARY_DIR}"
  OPENMASTER_EXE="$<TARGET_FILE:openmaster>")
add_dependencies(test_apps openmaster)
openmaster_target_defaults(test_apps)
gtest_discover_tests(test_apps WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
