openmaster_add_tests(model DEPS mujoco::mujoco orocos_kdl::orocos_kdl urdfdom::urdfdom_model)
