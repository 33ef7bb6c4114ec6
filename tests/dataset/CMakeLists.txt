# test_dataset: Parquet (against hand-written bytes, round trips, malformed files — the footer
# surgery uses the generated format structures — and files of independent JavaScript writers
# and readers, tests/dataset/js) and the LeRobot layout.
openmaster_add_tests(dataset DEPS nlohmann_json::nlohmann_json openmaster_dataset_format)
