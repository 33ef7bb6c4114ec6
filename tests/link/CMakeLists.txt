openmaster_add_tests(link DEPS openmaster_msgs_idl CycloneDDS::ddsc)
