# MuJoCo worlds (leader rig, follower scene), operator model, simulated devices, lockstep scheduler.
# Files: leader_* / operator_* / scheduler* belong to the simulated console, follower_* to the
# simulated follower.
set(sim_deps openmaster::core openmaster::model openmaster::devices mujoco::mujoco)
if(TARGET openmaster_follower)
  list(APPEND sim_deps openmaster::follower)
endif()
openmaster_add_part(sim DEPS ${sim_deps})
if(TARGET openmaster_sim)
  target_compile_definitions(openmaster_sim PUBLIC OPENMASTER_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
endif()
