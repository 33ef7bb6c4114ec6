#pragma once
// Time sources. Every OpenMaster timestamp is int64 nanoseconds from a Clock.
// Real mode: SteadyClock (CLOCK_MONOTONIC), loops sleep to absolute deadlines.
// Simulation: SimClock, advanced by the lockstep scheduler; sleeping on it moves time forward,
// so a session is deterministic and runs as fast as the CPU allows.

#include <atomic>
#include <cstdint>

namespace openmaster::core {

class Clock {
 public:
  virtual ~Clock() = default;
  // Current time, ns. Monotonic.
  [[nodiscard]] virtual int64_t now_ns() const = 0;
  // Blocks (real clock) or advances (simulated clock) until now_ns() >= deadline_ns.
  virtual void sleep_until_ns(int64_t deadline_ns) = 0;
};

// CLOCK_MONOTONIC; sleep_until_ns uses clock_nanosleep with TIMER_ABSTIME.
class SteadyClock final : public Clock {
 public:
  [[nodiscard]] int64_t now_ns() const override;
  void sleep_until_ns(int64_t deadline_ns) override;
};

// Simulated time, starting at start_ns. Thread-safe reads; advanced by one owner.
class SimClock final : public Clock {
 public:
  explicit SimClock(int64_t start_ns = 0) : now_(start_ns) {}
  [[nodiscard]] int64_t now_ns() const override { return now_.load(std::memory_order_acquire); }
  void sleep_until_ns(int64_t deadline_ns) override {
    if (deadline_ns > now_ns()) set_ns(deadline_ns);
  }
  void set_ns(int64_t t_ns) { now_.store(t_ns, std::memory_order_release); }
  void advance_ns(int64_t dt_ns) { now_.fetch_add(dt_ns, std::memory_order_acq_rel); }

 private:
  std::atomic<int64_t> now_;
};

}  // namespace openmaster::core
