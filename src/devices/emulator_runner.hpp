#pragma once
// Runs emulator step functions on their own thread at a fixed period on a clock (real-time
// operation of the emulators, e.g. `openmaster check --devices emulated`). Tests that want
// determinism call the emulators' step() themselves on a SimClock instead.

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>

#include "core/clock.hpp"

namespace openmaster::devices {

class EmulatorRunner {
 public:
  EmulatorRunner(std::function<void(int64_t now_ns)> step, core::Clock& clock, int64_t period_ns);
  ~EmulatorRunner();
  EmulatorRunner(const EmulatorRunner&) = delete;
  EmulatorRunner& operator=(const EmulatorRunner&) = delete;
  void start();
  void stop();
  [[nodiscard]] uint64_t steps() const { return steps_.load(); }

 private:
  std::function<void(int64_t)> step_;
  core::Clock& clock_;
  int64_t period_ns_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> steps_{0};
  std::thread thread_;
};

}  // namespace openmaster::devices
