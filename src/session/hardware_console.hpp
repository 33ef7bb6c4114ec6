#pragma once
// HardwareConsole: the console on its real devices, with a person at the handles — no simulated
// operator, the 200 Hz cycle on the wall clock. The same ConsoleSide (controllers, master state)
// as the simulated console; around it the safe start and the safe stop:
//
//   HardwareConsole console(config, source_dir);   // opens every bus (nothing moves)
//   console.start();     // preflight: every device answers, firmware bands, joint limits —
//                        // then activate with the outputs at zero
//   console.run(stop, sink);   // cycles; the outputs ramp 0 → 1 over ramp_s while the joint
//                              // speeds are watched (a runaway aborts to damped hold)
//   // every exit — end, signal, exception, a fault — stops exactly once: damped hold for
//   // stop_hold_s, then every device deactivated and the arms disabled (the destructor does it
//   // if nothing else did)
//
// estop() (page or keyboard): the PiPERs' e-stop frame, the wrist motors off, then the stop.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "core/clock.hpp"
#include "core/rate_loop.hpp"
#include "devices/devices_config.hpp"
#include "devices/hardware_devices.hpp"
#include "leader/config.hpp"
#include "session/console_side.hpp"
#include "session/page_control.hpp"

namespace openmaster::session {

struct HardwareConsoleConfig {
  devices::DevicesConfig devices;
  leader::LeaderConfig right = leader::default_leader_config(leader::Side::kRight);
  leader::LeaderConfig left = leader::default_leader_config(leader::Side::kLeft);
  devices::PreflightOptions preflight;
  double ramp_s = 1.5;         // outputs 0 → 1 after activation, s
  double runaway_rad_s = 1.5;  // a joint faster than this during the ramp aborts, rad/s
  double sag_rad_s = 0.5;      // during the ramp the damping keeps the uncompensated gravity
                               // from moving a joint faster than this, rad/s (< runaway_rad_s)
  double stop_hold_s = 0.3;    // damped hold before the devices are deactivated, s
  template <class V>
  void visit(V& v) {
    v("devices", devices);
    v("right", right);
    v("left", left);
    v("preflight", preflight);
    v("ramp_s", ramp_s);
    v("runaway_rad_s", runaway_rad_s);
    v("sag_rad_s", sag_rad_s);
    v("stop_hold_s", stop_hold_s);
  }
};

// Why the console stopped (printed and recorded).
enum class StopCause : uint8_t { kNone, kEnd, kSignal, kException, kFault, kRunaway, kEStop };
const char* stop_cause_name(StopCause cause);

struct HardwareConsoleStats {
  int64_t cycles = 0;
  int64_t overruns = 0;       // cycles that missed their 5 ms slot
  double max_late_ms = 0.0;   // worst wake-up lateness
  double ramp_done_s = -1.0;  // when the outputs reached 1 (−1: not reached)
  int64_t run_start_ns = -1;  // steady clock at run()'s start: the ramp's zero, ns
};

class HardwareConsole {
 public:
  // Opens every bus and builds the drivers and the controllers (setup: throws naming the key or
  // the device). Nothing is sent that moves anything.
  // page_pedals: each hand's pedal behind a PagePedal, driven by page() (the live page's or a
  // command file's engage / release / disable / estop).
  HardwareConsole(const HardwareConsoleConfig& config, const std::string& source_dir,
                  bool page_pedals = false);
  ~HardwareConsole();  // stop(kException) if still running: damped hold, then deactivate
  HardwareConsole(const HardwareConsole&) = delete;
  HardwareConsole& operator=(const HardwareConsole&) = delete;

  // Preflight, then activation with zero outputs. Throws (the preflight's refusal, or an
  // activation error — then every hand activated so far is deactivated). Returns the preflight
  // lines for the log.
  std::vector<std::string> start();

  // 200 Hz cycles until `stop` is set, `duration_s` (> 0) has passed, a hand's arm faults or the
  // ramp sees a runaway; `on_cycle(now_ns)` after each cycle (the DDS end, the recorder). Ends
  // with stop(cause). Returns the cause.
  StopCause run(const std::atomic<bool>& stop_flag, double duration_s,
                const std::function<void(int64_t)>& on_cycle);

  // Damped hold for stop_hold_s (on the wall clock), then every device deactivated. Exactly once;
  // never throws. `immediate`: no hold (a second Ctrl-C).
  void stop(StopCause cause, bool immediate = false) noexcept;
  // The PiPERs' e-stop frame and the wrist motors off, then stop(kEStop, immediate).
  void estop() noexcept;

  // A flag that cuts the damped hold of stop() short (a second Ctrl-C); nullptr: none.
  void set_immediate_stop(const std::atomic<bool>* flag) noexcept { immediate_ = flag; }
  // The page's control of hand h (page_pedals), else nullptr.
  [[nodiscard]] PageClutch* page(int h) noexcept {
    auto& p = page_[static_cast<std::size_t>(h)];
    return p ? &*p : nullptr;
  }

  [[nodiscard]] ConsoleSide& side() noexcept { return *side_; }
  [[nodiscard]] devices::HardwareDevices& hardware() noexcept { return *hw_; }
  [[nodiscard]] StopCause cause() const noexcept { return cause_; }
  [[nodiscard]] bool stopped() const noexcept { return stopped_; }
  [[nodiscard]] const HardwareConsoleStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const std::string& stop_detail() const noexcept { return detail_; }

 private:
  HardwareConsoleConfig config_;
  core::SteadyClock clock_;
  std::unique_ptr<devices::HardwareDevices> hw_;
  std::array<std::unique_ptr<PagePedal>, 2> page_pedal_;
  std::array<std::optional<PageClutch>, 2> page_;
  std::unique_ptr<ConsoleSide> side_;
  const std::atomic<bool>* immediate_ = nullptr;
  bool started_ = false, stopped_ = false;
  StopCause cause_ = StopCause::kNone;
  std::string detail_;
  HardwareConsoleStats stats_;
};

}  // namespace openmaster::session
