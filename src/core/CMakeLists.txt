openmaster_add_part(core DEPS Eigen3::Eigen yaml-cpp Threads::Threads)
