#pragma once
// The simulated console a `console` session runs on without hardware: the MuJoCo leader rig with
// either its simulated devices (sim) or the real drivers against the protocol emulators
// (emulated: virtual CAN, pty, pipe), on one lockstep scheduler, moved by the operator timeline.

#include <memory>
#include <string>

#include "core/clock.hpp"
#include "devices/devices_config.hpp"
#include "sim/emulated_rig.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::session {

class SimulatedConsoleRig {
 public:
  // backend: kSim or kEmulated (throws std::invalid_argument otherwise). `drivers` and
  // piper_firmware are used by the emulated backend only.
  SimulatedConsoleRig(devices::DeviceBackend backend, const sim::SimConsoleConfig& console,
                      const devices::DevicesConfig& drivers, const std::string& piper_firmware,
                      const std::string& source_dir);

  [[nodiscard]] core::SimClock& clock() noexcept { return clock_; }
  [[nodiscard]] sim::LockstepScheduler& scheduler() noexcept { return *scheduler_; }
  [[nodiscard]] sim::LeaderWorld& world();
  [[nodiscard]] sim::ConsoleDevices devices();
  [[nodiscard]] devices::DeviceBackend backend() const noexcept { return backend_; }
  // The emulated console (its link figures and emulators), or nullptr.
  [[nodiscard]] sim::EmulatedConsole* emulated() noexcept { return emulated_.get(); }
  // Registers the rig's nodes (call after the operator's: it sets each tick's inputs).
  void attach();
  // Once per 200 Hz cycle, after the controllers ran (the emulated link's figures).
  void account_cycle() noexcept;

 private:
  devices::DeviceBackend backend_;
  core::SimClock clock_;
  std::unique_ptr<sim::SimConsole> sim_;
  std::unique_ptr<sim::EmulatedConsole> emulated_;
  std::unique_ptr<sim::LockstepScheduler> scheduler_;
};

}  // namespace openmaster::session
