#include "core/realtime.hpp"

#include <pthread.h>
#include <sched.h>

#include <cstdio>
#include <cstring>

namespace openmaster::core {

bool set_realtime_priority(const char* who, int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    std::fprintf(stderr, "%s: SCHED_FIFO %d refused (%s); running time-shared\n", who, priority,
                 std::strerror(rc));
    return false;
  }
  return true;
}

}  // namespace openmaster::core
