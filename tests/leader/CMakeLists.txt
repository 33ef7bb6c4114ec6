# test_leader: controllers on analytic plants, thermal model against the paper's figures, grasp,
# clutch, estimator (with the real console-arm model), shipped configs, allocation guard.
# link is used only to check that MasterSample converts field for field into link::MasterState.
set(_leader_test_deps)
if(TARGET openmaster::link)
  list(APPEND _leader_test_deps openmaster::link)
endif()
openmaster_add_tests(leader DEPS ${_leader_test_deps})
