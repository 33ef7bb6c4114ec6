# test_calibration: every step end to end on the simulated console (seeded truth), the written
# config in the leader controllers (drift, duty), safety refusals, atomic writes, pedal key code.
openmaster_add_tests(calibration DEPS openmaster::sim mujoco::mujoco)
