openmaster_add_tests(core)
