# MCAP recording (ros2 profile, ros2msg schemas, CDR messages, zstd chunks) and its reader.
openmaster_add_part(record DEPS openmaster::core openmaster::link Threads::Threads
                    PRIVATE_DEPS zstd::libzstd_shared)
