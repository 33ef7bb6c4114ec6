# The sides as objects (console side, follower side), their mapping onto the recorded channels,
# the operator timeline, the page's control state machines and the slot monitor; a session is the
# wiring of these (sim_session).
openmaster_add_part(session DEPS openmaster::core openmaster::model openmaster::link
                    openmaster::devices openmaster::leader openmaster::follower openmaster::sim
                    openmaster::record openmaster::live fmt::fmt Threads::Threads)
