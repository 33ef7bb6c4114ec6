openmaster_add_part(follower DEPS openmaster::core openmaster::link)
# The FR3 chain builder (fr3_chain.cpp) needs the model part; it is compiled in once model has
# sources (parts are added in dependency order, so the check below sees model's target).
if(TARGET openmaster_follower AND TARGET openmaster::model)
  target_link_libraries(openmaster_follower PUBLIC openmaster::model)
  target_compile_definitions(openmaster_follower PUBLIC OPENMASTER_HAVE_MODEL=1)
endif()
