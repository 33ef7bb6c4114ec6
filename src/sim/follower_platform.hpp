#pragma once
// The patient-side configuration that matches the simulated platform: the adapters' and RCM
// controllers' geometry (trocar, port axis, home posture, instrument length, workspace box,
// alignment A) taken from a FollowerWorld, so that the controllers' model and the simulated
// robot agree. Everything else (gains, response, adapter limits) is kept from `base`.

#include "follower/follower_config.hpp"
#include "sim/follower_world.hpp"

namespace openmaster::sim {

// Per arm: trocar_F_m = the world's pivot; port z along the start shaft (flange → tip); q_home =
// the start posture; depth_max_m ≤ shaft length − 0.08 m; tip workspace = start tip ± 0.10 m;
// A = R_FS (console world axes parallel to the scene axes).
follower::FollowerConfig follower_config_for(follower::FollowerConfig base,
                                             const FollowerWorld& world);

}  // namespace openmaster::sim
