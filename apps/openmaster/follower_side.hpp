#pragma once
// Helper of the two-process session over DDS: real-time scheduling of either process. (The
// follower geometry comes from sim::follower_config_for, as in the in-process session.)

namespace openmaster::app {

// Puts the calling thread in SCHED_FIFO at `priority` (1..99). If the system refuses (no
// CAP_SYS_NICE, no rtprio limit) it says so on stderr, naming `who`, and the thread stays in the
// time-sharing class. Returns whether it worked.
bool set_realtime_priority(const char* who, int priority);

}  // namespace openmaster::app
