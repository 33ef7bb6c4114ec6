# The sides as objects (console side, follower side), their mapping onto the recorded channels,
# the operator timeline, the page's control state machines and the slot monitor; a session is the
# wiring of these (sim_session); the safety envelope of every config a command loads.
openmaster_add_part(session DEPS openmaster::core openmaster::model openmaster::link
                    openmaster::devices openmaster::leader openmaster::calibration openmaster::follower openmaster::sim
                    openmaster::record openmaster::live fmt::fmt nlohmann_json::nlohmann_json
                    Threads::Threads)
