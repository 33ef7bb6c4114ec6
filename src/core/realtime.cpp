#include "core/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define OPENMASTER_SANITIZED_BUILD 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define OPENMASTER_SANITIZED_BUILD 1
#endif
#endif

namespace openmaster::core {

bool set_realtime_priority(const char* who, int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    std::fprintf(stderr, "%s: SCHED_FIFO %d refused (%s); running time-shared\n", who, priority,
                 std::strerror(rc));
  }
  (void)lock_process_memory(who);
  return rc == 0;
}

namespace {
std::atomic<int> g_device_io_priority{0};
}  // namespace

void set_device_io_priority(int priority) noexcept {
  g_device_io_priority.store(priority > 0 && priority <= 99 ? priority : 0);
}

bool enter_device_io_priority() noexcept {
  const int priority = g_device_io_priority.load();
  if (priority <= 0) return false;
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
}

bool lock_process_memory(const char* who) {
#ifdef OPENMASTER_SANITIZED_BUILD
  // The sanitizers intercept mlockall and do nothing (their shadow memory is terabytes of
  // reserved address space): say so by the return value rather than claim a lock.
  (void)who;
  return false;
#else
  static std::once_flag once;
  static bool locked = false;
  std::call_once(once, [who] {
    if (::mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      locked = true;
      return;
    }
    const int err = errno;
    rlimit lim{};
    (void)::getrlimit(RLIMIT_MEMLOCK, &lim);
    std::fprintf(stderr,
                 "%s: memory not locked: mlockall refused (%s; RLIMIT_MEMLOCK %llu bytes); the "
                 "loops may wait for page faults\n",
                 who, std::strerror(err), static_cast<unsigned long long>(lim.rlim_cur));
  });
  return locked;
#endif
}

}  // namespace openmaster::core
