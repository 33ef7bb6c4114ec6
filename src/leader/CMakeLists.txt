# Operator side: arm gravity compensation, wrist controller + thermal model, grasp, clutch,
# master-state estimation (DESIGN.md §2: core, model, devices interfaces only).
set(_leader_deps openmaster::core openmaster::devices)
if(TARGET openmaster::model)
  list(APPEND _leader_deps openmaster::model)
endif()
openmaster_add_part(leader DEPS ${_leader_deps})
