#include "session/console_rig.hpp"

#include <stdexcept>

namespace openmaster::session {

SimulatedConsoleRig::SimulatedConsoleRig(devices::DeviceBackend backend,
                                         const sim::SimConsoleConfig& console,
                                         const devices::DevicesConfig& drivers,
                                         const std::string& piper_firmware,
                                         const std::string& source_dir)
    : backend_(backend) {
  if (backend == devices::DeviceBackend::kSim) {
    sim::SimConsoleConfig c = console;
    c.devices = devices::DeviceBackend::kSim;
    sim_ = std::make_unique<sim::SimConsole>(c, clock_, source_dir);
  } else if (backend == devices::DeviceBackend::kEmulated) {
    sim::EmulatedConsoleConfig ec;
    ec.console = console;
    ec.devices = drivers;
    ec.devices.backend = devices::DeviceBackend::kEmulated;
    ec.piper_firmware = piper_firmware;
    emulated_ = std::make_unique<sim::EmulatedConsole>(ec, clock_, source_dir);
  } else {
    throw std::invalid_argument(
        "simulated console rig: devices must be sim or emulated (hardware has no rig)");
  }
  scheduler_ = std::make_unique<sim::LockstepScheduler>(clock_, console.scheduler);
}

sim::LeaderWorld& SimulatedConsoleRig::world() { return sim_ ? sim_->world() : emulated_->world(); }

sim::ConsoleDevices SimulatedConsoleRig::devices() {
  return sim_ ? sim_->devices() : emulated_->devices();
}

void SimulatedConsoleRig::attach() {
  if (sim_) sim_->attach(*scheduler_);
  if (emulated_) emulated_->attach(*scheduler_);
}

void SimulatedConsoleRig::account_cycle() noexcept {
  if (emulated_) emulated_->account_cycle();
}

}  // namespace openmaster::session
