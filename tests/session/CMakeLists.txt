# The safety envelope's 582 per-key cases (two per bounded key) run as one CTest entry.
openmaster_add_tests(session GROUPED "EveryBoundedKey/*")
