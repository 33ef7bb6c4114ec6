#pragma once
// SlotMonitor: whether a periodic loop of a simulated session ran in its slots. Every cycle
// reports its simulated time; a cycle whose time is not one period after the previous one
// missed its slot. In a paced session (wall-clock pacing at real_time_factor) it also measures
// the wall-clock lag behind the paced schedule: a cycle more than one period behind is late
// (missed), a run of consecutive late cycles is one overrun. The reference is the first cycle
// after the session's first tick (the scheduler starts pacing at the end of tick 0, so set-up
// and the first tick's work are not lateness). Never allocates.

#include <cstdint>

#include "core/clock.hpp"

namespace openmaster::session {

struct SlotFigures {
  int64_t missed = 0;    // off-slot or late cycles
  int64_t overruns = 0;  // episodes of lateness
  int64_t max_late_ns = 0;
  int64_t cycles = 0;
};

class SlotMonitor {
 public:
  // wall: the clock the pacing follows (nullptr: not paced, slots only). start_ns: the session's
  // first simulated time (its cycle is not measured for lateness).
  SlotMonitor(int64_t period_ns, const core::Clock* wall, double real_time_factor,
              int64_t start_ns) noexcept
      : period_ns_(period_ns), wall_(wall), rtf_(real_time_factor), start_ns_(start_ns) {}

  void cycle(int64_t now_ns) noexcept;
  [[nodiscard]] const SlotFigures& figures() const noexcept { return f_; }
  [[nodiscard]] int64_t period_ns() const noexcept { return period_ns_; }

 private:
  int64_t period_ns_;
  const core::Clock* wall_;
  double rtf_;
  int64_t start_ns_;
  int64_t last_ns_ = -1;
  int64_t wall0_ns_ = -1, sim0_ns_ = 0;
  bool was_late_ = false;
  SlotFigures f_;
};

}  // namespace openmaster::session
