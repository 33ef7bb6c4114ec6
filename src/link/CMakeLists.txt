openmaster_add_part(link DEPS openmaster::core)
