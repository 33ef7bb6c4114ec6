#include "devices/emulator_runner.hpp"

#include <stdexcept>

namespace openmaster::devices {

EmulatorRunner::EmulatorRunner(std::function<void(int64_t)> step, core::Clock& clock,
                               int64_t period_ns)
    : step_(std::move(step)), clock_(clock), period_ns_(period_ns) {
  if (period_ns_ <= 0) throw std::invalid_argument("EmulatorRunner: period must be > 0 ns");
}

EmulatorRunner::~EmulatorRunner() { stop(); }

void EmulatorRunner::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] {
    int64_t next = clock_.now_ns();
    while (!stop_.load()) {
      step_(clock_.now_ns());
      steps_.fetch_add(1);
      next += period_ns_;
      clock_.sleep_until_ns(next);
    }
  });
}

void EmulatorRunner::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

}  // namespace openmaster::devices
