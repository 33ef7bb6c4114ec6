#pragma once
// SlotMonitor: whether a periodic loop of a simulated session ran in its slots. Every cycle
// reports its simulated time; a cycle whose time is not one period after the previous one
// missed its slot. In a paced session (wall-clock pacing at real_time_factor) it also measures
// the wall-clock lag behind the paced schedule: a cycle more than one period behind is late
// (missed), a run of consecutive late cycles is one overrun. The reference is the first cycle
// after the session's first tick (the scheduler starts pacing at the end of tick 0, so set-up
// and the first tick's work are not lateness). cycle() never allocates.
//
// Paced sessions also keep the distribution of each cycle's wake-up lateness: a histogram of the
// lag behind the paced schedule in 1 µs bins, allocated at construction, from which lateness()
// gives p50/p99/max. Its reference is the earliest wake of the run (the smallest lag seen), not
// the first cycle, so a late first cycle does not shift every figure: a lateness is how much later
// a cycle woke than the best-placed cycle of the run (a lower bound of the lag behind the
// scheduler's own deadline, by that best wake's latency, a few µs).

#include <cstdint>
#include <optional>
#include <vector>

#include "core/clock.hpp"

namespace openmaster::session {

struct SlotFigures {
  int64_t missed = 0;    // off-slot or late cycles
  int64_t overruns = 0;  // episodes of lateness
  int64_t max_late_ns = 0;
  int64_t cycles = 0;
};

// Wake-up lateness of a paced loop's cycles, ns, relative to the run's earliest wake.
struct LatenessFigures {
  int64_t samples = 0;       // cycles measured (the cycles after the reference one)
  int64_t p50_ns = 0;        // median, 1 µs resolution
  int64_t p99_ns = 0;        // 99th percentile (nearest rank), 1 µs resolution
  int64_t max_ns = 0;        // exact
  int64_t out_of_range = 0;  // samples beyond the histogram (clamped to its ends)
};

// Lag samples (ns) in 1 µs bins over [−kBelowNs, kAboveNs), with the exact min and max.
class LagHistogram {
 public:
  static constexpr int64_t kBinNs = 1000;
  static constexpr int64_t kBelowNs = 20'000'000;  // a first cycle up to 20 ms late
  static constexpr int64_t kAboveNs = 80'000'000;
  LagHistogram() : bins_(static_cast<std::size_t>((kBelowNs + kAboveNs) / kBinNs), 0) {}
  void add(int64_t lag_ns) noexcept;
  // Percentiles of lag − min(lag).
  [[nodiscard]] LatenessFigures figures() const noexcept;

 private:
  [[nodiscard]] int64_t percentile(double p) const noexcept;
  std::vector<uint32_t> bins_;
  int64_t n_ = 0, min_ = 0, max_ = 0, out_ = 0;
};

class SlotMonitor {
 public:
  // wall: the clock the pacing follows (nullptr: not paced, slots only). start_ns: the session's
  // first simulated time (its cycle is not measured for lateness).
  // A paced monitor allocates its lag histogram here (setup).
  SlotMonitor(int64_t period_ns, const core::Clock* wall, double real_time_factor, int64_t start_ns)
      : period_ns_(period_ns), wall_(wall), rtf_(real_time_factor), start_ns_(start_ns) {
    if (wall_ != nullptr) lag_.emplace();
  }

  void cycle(int64_t now_ns) noexcept;
  [[nodiscard]] const SlotFigures& figures() const noexcept { return f_; }
  [[nodiscard]] int64_t period_ns() const noexcept { return period_ns_; }
  // Wake-up lateness percentiles (zeros when not paced).
  [[nodiscard]] LatenessFigures lateness() const noexcept {
    return lag_ ? lag_->figures() : LatenessFigures{};
  }

 private:
  int64_t period_ns_;
  const core::Clock* wall_;
  double rtf_;
  int64_t start_ns_;
  int64_t last_ns_ = -1;
  int64_t wall0_ns_ = -1, sim0_ns_ = 0;
  bool was_late_ = false;
  SlotFigures f_;
  std::optional<LagHistogram> lag_;  // when paced
};

}  // namespace openmaster::session
