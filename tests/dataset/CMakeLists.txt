# test_dataset: Parquet (against hand-written bytes, round trips, malformed files — the footer
# surgery uses the generated format structures — and files of independent JavaScript writers
# and readers, tests/dataset/js) and `openmaster export --lerobot` end to end.
openmaster_add_tests(dataset DEPS nlohmann_json::nlohmann_json openmaster_dataset_format)
if(TARGET test_dataset)
  target_compile_definitions(test_dataset PRIVATE OPENMASTER_EXE="$<TARGET_FILE:openmaster>")
  add_dependencies(test_dataset openmaster)
endif()
