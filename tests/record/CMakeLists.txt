openmaster_add_tests(record DEPS zstd::libzstd_shared nlohmann_json::nlohmann_json)
if(TARGET test_record)
  # js_reader_test.cpp also checks a real session file written by `openmaster sim`.
  target_compile_definitions(test_record PRIVATE OPENMASTER_EXE="$<TARGET_FILE:openmaster>")
  add_dependencies(test_record openmaster)
endif()
