openmaster_add_part(devices DEPS openmaster::core Threads::Threads fmt::fmt)
