openmaster_add_tests(live DEPS openmaster::record zstd::libzstd_shared nlohmann_json::nlohmann_json)
if(TARGET test_live)
  # live_replay_cli_test.cpp replays a recording with `openmaster replay`.
  target_compile_definitions(test_live PRIVATE OPENMASTER_EXE="$<TARGET_FILE:openmaster>")
  add_dependencies(test_live openmaster)
endif()
