openmaster_add_part(analysis DEPS openmaster::core Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt)
