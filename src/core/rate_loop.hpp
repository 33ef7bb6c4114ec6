#pragma once
// Fixed-rate loop with absolute deadlines (no drift): cycle k is due at t0 + k·period.
// A cycle that starts after its successor's deadline is an overrun: it is counted and the
// schedule skips the missed slots (it does not try to catch up with a burst of cycles).
// Jitter = actual wake time − scheduled deadline, tracked as running statistics (ns).

#include <cstdint>

#include "core/clock.hpp"
#include "core/stats.hpp"

namespace openmaster::core {

struct RateLoopStats {
  int64_t cycles = 0;
  int64_t overruns = 0;        // cycles that missed their slot
  int64_t missed_slots = 0;    // slots skipped because of overruns
  RunningStats jitter_ns;      // wake-up lateness, ns
  RunningStats cycle_time_ns;  // work time per cycle, ns (from wake to the next wait call)
};

class RateLoop {
 public:
  RateLoop(Clock& clock, int64_t period_ns);

  // Sets the first deadline to now (the first wait returns at once).
  void start();
  // Sleeps until the next deadline; returns the deadline that this cycle is scheduled for.
  // Never allocates.
  int64_t wait_next();

  [[nodiscard]] int64_t period_ns() const { return period_ns_; }
  [[nodiscard]] const RateLoopStats& stats() const { return stats_; }
  [[nodiscard]] int64_t next_deadline_ns() const { return next_deadline_ns_; }

 private:
  Clock& clock_;
  int64_t period_ns_;
  int64_t next_deadline_ns_ = 0;
  int64_t last_wake_ns_ = -1;
  RateLoopStats stats_;
};

}  // namespace openmaster::core
