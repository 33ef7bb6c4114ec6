#pragma once
// Real-time scheduling of the calling thread, for the real-mode loops (console 200 Hz, follower
// 1 kHz) and the threads that feed them.

namespace openmaster::core {

// Puts the calling thread in SCHED_FIFO at `priority` (1..99). If the system refuses (no
// CAP_SYS_NICE, no rtprio limit) it says so on stderr, naming `who`, and the thread stays in the
// time-sharing class. Returns whether it worked. Setup only (prints on refusal).
bool set_realtime_priority(const char* who, int priority);

}  // namespace openmaster::core
