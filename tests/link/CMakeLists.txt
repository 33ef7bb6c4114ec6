openmaster_add_tests(link)
