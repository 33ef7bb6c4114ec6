// timer_jitter: the machine's own wake-up lateness, the reference for the paced sessions'
// missed-deadline counts (scripts/bench, section "live").
//
// A bare loop that sleeps to absolute deadlines t0 + k·PERIOD (default 1 ms) on CLOCK_MONOTONIC
// (clock_nanosleep, TIMER_ABSTIME), optionally on SCHED_FIFO with its memory locked, and does
// nothing else. A paced `openmaster sim` counts a cycle as missed when the wall clock is more than
// one period ahead of it (1 ms for the 1 kHz loop, 5 ms for the 200 Hz loop), so this prints the
// same two counts for a loop that has no work at all: what the operating system and the
// hypervisor alone cost. It also prints the lateness distribution (wake − deadline: p50, p99 by
// nearest rank, max, min), the floor of a paced loop's wake-up lateness (scripts/bench-rt runs
// it at 5 ms beside the 200 Hz console cycle).
//
//   timer_jitter [SECONDS=60] [RT_PRIORITY=0] [PERIOD_MS=1]
// Prints: "timer_jitter: 60000 wake-ups at 1 kHz, SCHED_FIFO 20: late > 1 ms 93, late > 5 ms 0,
//          max late 3.39 ms, mean late 0.079 ms, p50 late 0.052 ms, p99 late 0.311 ms, min late
//          0.004 ms"

#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace {

double diff_ms(const timespec& a, const timespec& b) {  // a − b, ms
  return static_cast<double>(a.tv_sec - b.tv_sec) * 1e3 +
         static_cast<double>(a.tv_nsec - b.tv_nsec) * 1e-6;
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 60.0;
  const int priority = argc > 2 ? std::atoi(argv[2]) : 0;
  const double period_ms = argc > 3 ? std::atof(argv[3]) : 1.0;
  if (!(seconds > 0.0) || priority < 0 || priority > 99 || !(period_ms >= 0.01) ||
      period_ms > 1000.0) {
    std::fprintf(stderr,
                 "usage: timer_jitter [SECONDS>0] [RT_PRIORITY 0..99] [PERIOD_MS 0.01..1000]\n");
    return 2;
  }
  const auto period_ns = static_cast<long>(period_ms * 1e6);
  if (priority > 0) {
    sched_param sp{};
    sp.sched_priority = priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "timer_jitter: SCHED_FIFO %d: %s\n", priority, std::strerror(errno));
      return 1;
    }
    (void)mlockall(MCL_CURRENT | MCL_FUTURE);
  }
  const long n = std::max(1L, static_cast<long>(seconds * 1e9 / static_cast<double>(period_ns)));
  std::vector<double> late_ms(
      static_cast<std::size_t>(n));  // before the loop: it allocates nothing
  long late_1ms = 0, late_5ms = 0;
  double max_ms = 0.0, sum_ms = 0.0;
  timespec deadline{};
  clock_gettime(CLOCK_MONOTONIC, &deadline);
  for (long i = 0; i < n; ++i) {
    deadline.tv_nsec += period_ns;
    while (deadline.tv_nsec >= 1'000'000'000) {
      deadline.tv_nsec -= 1'000'000'000;
      ++deadline.tv_sec;
    }
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
    }
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    const double late = diff_ms(now, deadline);
    max_ms = std::max(max_ms, late);
    sum_ms += late;
    late_ms[static_cast<std::size_t>(i)] = late;
    if (late > 1.0) ++late_1ms;
    if (late > 5.0) ++late_5ms;
  }
  std::sort(late_ms.begin(), late_ms.end());
  const auto rank = [&](double p) {  // nearest rank
    const auto r = static_cast<long>(std::ceil(p * static_cast<double>(n)));
    return late_ms[static_cast<std::size_t>(std::clamp(r, 1L, n) - 1)];
  };
  char rate[32];
  if (period_ns % 1'000'000 == 0 && 1'000'000'000 % period_ns == 0 && period_ns <= 1'000'000) {
    std::snprintf(rate, sizeof(rate), "%ld kHz", 1'000'000 / period_ns);
  } else {
    std::snprintf(rate, sizeof(rate), "%g Hz", 1e9 / static_cast<double>(period_ns));
  }
  std::printf(
      "timer_jitter: %ld wake-ups at %s, %s%d: late > 1 ms %ld, late > 5 ms %ld, max late "
      "%.2f ms, mean late %.3f ms, p50 late %.3f ms, p99 late %.3f ms, min late %.3f ms\n",
      n, rate, priority > 0 ? "SCHED_FIFO " : "SCHED_OTHER ", priority, late_1ms, late_5ms, max_ms,
      sum_ms / static_cast<double>(n), rank(0.50), rank(0.99), late_ms.front());
  return 0;
}
