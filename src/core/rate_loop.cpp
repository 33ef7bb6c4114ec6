#include "core/rate_loop.hpp"

#include <stdexcept>

namespace openmaster::core {

RateLoop::RateLoop(Clock& clock, int64_t period_ns) : clock_(clock), period_ns_(period_ns) {
  if (period_ns <= 0) throw std::invalid_argument("RateLoop: period_ns must be > 0");
}

void RateLoop::start() {
  next_deadline_ns_ = clock_.now_ns();
  last_wake_ns_ = -1;
  stats_ = RateLoopStats{};
}

int64_t RateLoop::wait_next() {
  const int64_t before_wait = clock_.now_ns();
  if (last_wake_ns_ >= 0) {
    stats_.cycle_time_ns.add(static_cast<double>(before_wait - last_wake_ns_));
  }
  // If the work of the previous cycle ran past this cycle's deadline by a whole period or more,
  // the slot is lost: count the overrun and move the deadline to the next slot in the future.
  if (last_wake_ns_ >= 0 && before_wait >= next_deadline_ns_ + period_ns_) {
    const int64_t behind = (before_wait - next_deadline_ns_) / period_ns_;
    stats_.overruns += 1;
    stats_.missed_slots += behind;
    next_deadline_ns_ += behind * period_ns_;
  } else if (last_wake_ns_ >= 0 && before_wait > next_deadline_ns_) {
    // Late but within the slot: counts as an overrun of this deadline, no slot skipped.
    stats_.overruns += 1;
  }
  const int64_t deadline = next_deadline_ns_;
  clock_.sleep_until_ns(deadline);
  const int64_t woke = clock_.now_ns();
  stats_.jitter_ns.add(static_cast<double>(woke - deadline));
  stats_.cycles += 1;
  last_wake_ns_ = woke;
  next_deadline_ns_ = deadline + period_ns_;
  return deadline;
}

}  // namespace openmaster::core
