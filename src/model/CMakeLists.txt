openmaster_add_part(model DEPS openmaster::core PRIVATE_DEPS urdfdom::urdfdom_model)
