#include "session/hardware_console.hpp"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <thread>

namespace openmaster::session {

const char* stop_cause_name(StopCause cause) {
  switch (cause) {
    case StopCause::kNone:
      return "none";
    case StopCause::kEnd:
      return "end";
    case StopCause::kSignal:
      return "signal";
    case StopCause::kException:
      return "exception";
    case StopCause::kFault:
      return "fault";
    case StopCause::kRunaway:
      return "runaway";
    case StopCause::kEStop:
      return "e-stop";
  }
  return "?";
}

namespace {

std::array<leader::ConsoleHandDevices, 2> hand_devices(
    devices::HardwareDevices& hw, const std::array<std::unique_ptr<PagePedal>, 2>& page) {
  std::array<leader::ConsoleHandDevices, 2> out;
  for (std::size_t h = 0; h < 2; ++h) {
    devices::HandHardware& d = hw.hand(h);
    devices::ClutchPedal* pedal = d.pedal.get();
    if (page[h]) pedal = page[h].get();
    out[h] = {d.arm.get(), {d.wrist[0].get(), d.wrist[1].get()}, d.grasp.get(), pedal};
  }
  return out;
}

}  // namespace

HardwareConsole::HardwareConsole(const HardwareConsoleConfig& config, const std::string& source_dir,
                                 bool page_pedals)
    : config_(config) {
  if (config_.devices.backend != devices::DeviceBackend::kHardware) {
    throw std::invalid_argument("hardware console: the device file's backend is not hardware");
  }
  if (config_.devices.hands.size() != 2 || config_.devices.hands[0].side != "right" ||
      config_.devices.hands[1].side != "left") {
    throw std::invalid_argument(
        "hardware console: the device file must list the right hand, then the left");
  }
  if (!(config_.ramp_s >= 0.0) || !(config_.runaway_rad_s > 0.0) || !(config_.stop_hold_s >= 0.0) ||
      !(config_.sag_rad_s > 0.0 && config_.sag_rad_s < config_.runaway_rad_s)) {
    throw std::invalid_argument(
        "hardware console: ramp_s, stop_hold_s ≥ 0, runaway_rad_s > 0 and 0 < sag_rad_s < "
        "runaway_rad_s");
  }
  // The safe stop ends with the arms disabled (0x471), whatever the device file says for other
  // users of the driver: a stray frame after the stop can then move nothing.
  for (devices::HandDevicesConfig& h : config_.devices.hands) h.arm.disable_on_deactivate = true;
  hw_ = std::make_unique<devices::HardwareDevices>(config_.devices, clock_);
  for (std::size_t h = 0; h < 2 && page_pedals; ++h) {
    page_pedal_[h] = std::make_unique<PagePedal>(*hw_->hand(h).pedal);
    page_[h].emplace(*page_pedal_[h]);
  }
  side_ = std::make_unique<ConsoleSide>(
      std::array<leader::LeaderConfig, 2>{config_.right, config_.left}, source_dir,
      hand_devices(*hw_, page_pedal_));
}

HardwareConsole::~HardwareConsole() {
  if (started_ && !stopped_) stop(StopCause::kException);
}

std::vector<std::string> HardwareConsole::start() {
  std::vector<std::string> lines = hw_->preflight(config_.preflight);
  for (int h = 0; h < 2; ++h) side_->hand(h).set_output_gain(0.0);
  started_ = true;
  side_->activate();  // all or nothing; on a throw the side has deactivated what it activated
  return lines;
}

StopCause HardwareConsole::run(const std::atomic<bool>& stop_flag, double duration_s,
                               const std::function<void(int64_t)>& on_cycle) {
  core::RateLoop loop(clock_, kConsolePeriodNs);
  loop.start();
  const int64_t t0 = clock_.now_ns();
  stats_.run_start_ns = t0;
  StopCause cause = StopCause::kEnd;
  try {
    while (true) {
      const int64_t due = loop.wait_next();
      const int64_t now = clock_.now_ns();
      stats_.max_late_ms = std::max(stats_.max_late_ms, static_cast<double>(now - due) * 1e-6);
      const double t = static_cast<double>(now - t0) * 1e-9;
      // The ramp: outputs 0 → 1, the joint speeds watched until it is done.
      const double gain = config_.ramp_s > 0.0 ? std::min(1.0, t / config_.ramp_s) : 1.0;
      for (int h = 0; h < 2; ++h) side_->hand(h).set_output_gain(gain, config_.sag_rad_s);
      if (gain >= 1.0 && stats_.ramp_done_s < 0.0) stats_.ramp_done_s = t;
      side_->cycle(now);
      ++stats_.cycles;
      if (on_cycle) on_cycle(now);
      if (stopped_) {  // stopped from inside the cycle (an e-stop)
        cause = cause_;
        break;
      }
      if (gain < 1.0) {
        for (int h = 0; h < 2; ++h) {
          const auto& qd = side_->hand(h).arm_feedback().qd_rad_s;
          for (std::size_t j = 0; j < qd.size(); ++j) {
            if (std::abs(qd[j]) > config_.runaway_rad_s) {
              detail_ = fmt::format("{} joint {} at {:.2f} rad/s during the ramp (limit {:.2f})",
                                    h == 0 ? "right" : "left", j + 1, qd[j], config_.runaway_rad_s);
              cause = StopCause::kRunaway;
            }
          }
        }
        if (cause == StopCause::kRunaway) break;
      }
      bool fault = false;
      for (int h = 0; h < 2; ++h) {
        const devices::PiperArm& arm = *hw_->hand(static_cast<std::size_t>(h)).arm;
        if (arm.state() == devices::DeviceState::kFault) {
          detail_ = fmt::format("{}: {}", arm.name(), arm.fault().what);
          fault = true;
        }
      }
      if (fault) {
        cause = StopCause::kFault;
        break;
      }
      if (stop_flag.load(std::memory_order_relaxed)) {
        cause = StopCause::kSignal;
        break;
      }
      if (duration_s > 0.0 && t >= duration_s) break;
    }
  } catch (...) {
    stats_.overruns = loop.stats().overruns;
    this->stop(StopCause::kException);
    throw;
  }
  stats_.overruns = loop.stats().overruns;
  this->stop(cause);
  return cause;
}

void HardwareConsole::stop(StopCause cause, bool immediate) noexcept {
  if (stopped_) return;
  stopped_ = true;
  cause_ = cause;
  if (!started_) return;
  if (!immediate && config_.stop_hold_s > 0.0) {
    // Damped hold on the wall clock, then the devices off.
    core::RateLoop loop(clock_, kConsolePeriodNs);
    loop.start();
    const int64_t end = clock_.now_ns() + static_cast<int64_t>(config_.stop_hold_s * 1e9);
    while (clock_.now_ns() < end &&
           (immediate_ == nullptr || !immediate_->load(std::memory_order_relaxed))) {
      (void)loop.wait_next();
      for (int h = 0; h < 2; ++h) side_->hand(h).damped_hold_cycle(clock_.now_ns());
    }
  }
  side_->stop();
}

void HardwareConsole::estop() noexcept {
  if (started_ && !stopped_) {
    for (std::size_t h = 0; h < hw_->hands(); ++h) {
      hw_->hand(h).arm->estop();
      for (auto& w : hw_->hand(h).wrist) w->motor_off();  // 0x80
    }
  }
  stop(StopCause::kEStop, true);
}

}  // namespace openmaster::session
