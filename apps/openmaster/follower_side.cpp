#include "openmaster/follower_side.hpp"

#include <fmt/core.h>
#include <pthread.h>
#include <sched.h>

#include <cstring>

namespace openmaster::app {

bool set_realtime_priority(const char* who, int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    fmt::print(stderr, "{}: SCHED_FIFO {} refused ({}); running time-shared\n", who, priority,
               std::strerror(rc));
    return false;
  }
  return true;
}

}  // namespace openmaster::app
