openmaster_add_part(analysis DEPS openmaster::core Eigen3::Eigen)
