openmaster_add_tests(record DEPS zstd::libzstd_shared)
