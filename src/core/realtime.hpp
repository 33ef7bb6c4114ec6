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

// The SCHED_FIFO priority that device I/O threads (the SLCAN adapters' and grasp sensors' readers)
// take when they start; 0 (the default) leaves them time-shared. A loop on SCHED_FIFO whose
// feedback arrives through a time-shared reader still starves with it when the host is busy: a
// console beside two busy processes tripped its PiPER's 25 ms feedback watchdog within 4 s, its
// own cycle never late. Set once at setup, before the devices open.
void set_device_io_priority(int priority) noexcept;

// Called by a device I/O thread as it starts: puts it at the priority set above, if any. Prints
// nothing (the loop's own set_realtime_priority reports a refusal); returns whether it is now on
// SCHED_FIFO.
bool enter_device_io_priority() noexcept;

}  // namespace openmaster::core
