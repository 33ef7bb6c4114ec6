openmaster_add_tests(devices)
if(TARGET test_devices)
  # the fuzz harnesses are shared with the corpus replay test
  target_include_directories(test_devices PRIVATE ${PROJECT_SOURCE_DIR}/fuzz)
endif()
