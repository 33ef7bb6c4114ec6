openmaster_add_part(follower DEPS openmaster::core openmaster::link)
# The FR3 chain builder (fr3_chain.cpp) needs the model part; it is compiled in once model has
# sources (parts are added in dependency order, so the check below sees model's target).
if(TARGET openmaster_follower AND TARGET openmaster::model)
  target_link_libraries(openmaster_follower PUBLIC openmaster::model)
  target_compile_definitions(openmaster_follower PUBLIC OPENMASTER_HAVE_MODEL=1)
endif()
# The 1 kHz RCM path (Eigen-heavy kinematics and least squares) keeps its real-time budget in a
# Debug build too (e.g. a sanitized debug tree running the real-time multi-process tests): at -O0
# one arm's step takes ~1.5 ms under ASan. Other configurations keep their own flags.
if(TARGET openmaster_follower)
  target_compile_options(openmaster_follower PRIVATE $<$<CONFIG:Debug>:-O2>)
endif()
