#pragma once
// Helpers of the two-process session over DDS: the patient side on the simulated dual-FR3
// platform (`follower` command) and real-time scheduling of either process.

#include "follower/follower_config.hpp"
#include "sim/follower_world.hpp"

namespace openmaster::app {

// The follower config the adapters and RCM controllers use, with each arm's geometry (trocar,
// port axis, home posture, instrument length, workspace box around the start tip, alignment A)
// taken from the simulated platform, so that the controller's model and the simulated robot
// agree. The same derivation as the in-process `openmaster sim` session.
follower::FollowerConfig follower_config_for_world(follower::FollowerConfig f,
                                                   sim::FollowerWorld& world);

// Puts the calling thread in SCHED_FIFO at `priority` (1..99). If the system refuses (no
// CAP_SYS_NICE, no rtprio limit) it says so on stderr, naming `who`, and the thread stays in the
// time-sharing class. Returns whether it worked.
bool set_realtime_priority(const char* who, int priority);

}  // namespace openmaster::app
