#pragma once
// Real-time mode, for the real-mode loops (console 200 Hz, follower 1 kHz) and the threads that
// feed them: SCHED_FIFO for the calling thread (threads it creates afterwards inherit it) and the
// process's memory locked, so a loop never waits for the kernel to page in a stack, heap or code
// page it touches for the first time after start-up.

namespace openmaster::core {

// Puts the calling thread in SCHED_FIFO at `priority` (1..99), then locks the process's memory
// (lock_process_memory). If the system refuses the priority (no CAP_SYS_NICE, no rtprio limit)
// it says so on stderr, naming `who`, and the thread stays in the time-sharing class. Returns
// whether the priority was granted. Setup only (prints on refusal).
bool set_realtime_priority(const char* who, int priority);

// mlockall(MCL_CURRENT | MCL_FUTURE), once per process: every page mapped now or later stays
// resident. A refusal (RLIMIT_MEMLOCK without CAP_IPC_LOCK) is printed on stderr naming `who`
// and the limit. In a sanitized build it returns false and does nothing: the sanitizers intercept
// mlockall as a no-op (their shadow memory is terabytes of reserved address space). Returns
// whether the memory is locked.
bool lock_process_memory(const char* who);

}  // namespace openmaster::core
