set(sim_test_deps mujoco::mujoco)
foreach(part leader follower link)
  if(TARGET openmaster_${part})
    list(APPEND sim_test_deps openmaster::${part})
  endif()
endforeach()
openmaster_add_tests(sim DEPS ${sim_test_deps})

# Not a test: regenerates the checked-in models/follower_scene.xml, which the test
# FollowerWorld.CheckedInSceneFileIsTheGeneratedSceneAndLoads only compares (docs/testing.md).
if(TARGET test_sim)
  add_executable(write_follower_scene tools/write_follower_scene.cpp)
  target_link_libraries(write_follower_scene PRIVATE openmaster::sim mujoco::mujoco)
  target_compile_definitions(write_follower_scene PRIVATE OPENMASTER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  openmaster_target_defaults(write_follower_scene)
endif()
