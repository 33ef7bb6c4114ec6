#pragma once
// The narrow device interfaces (DESIGN.md §2, STYLE.md item 4). Drivers (SocketCAN PiPER, LK
// MF4005, serial grasp sensor, evdev pedal), protocol emulators and simulated devices implement
// them; controllers use only these. No DDS, MuJoCo or OS types appear here.
//
// Lifecycle: Unconfigured --configure()--> Inactive --activate()--> Active --deactivate()-->
// Inactive. Any state may go to Fault; clear_fault() returns to Inactive when the cause is gone.
// configure()/activate() run at setup: they may allocate and throw (with context). read()/write()
// run on the control path: they never allocate or block, and report problems as values.

#include <cstdint>

namespace openmaster::devices {

enum class DeviceState : uint8_t { kUnconfigured, kInactive, kActive, kFault };

// What stands behind a console's devices: the simulated rig's devices (sim part), the real
// drivers against protocol emulators, or the real drivers on the real hardware.
enum class DeviceBackend : uint8_t { kSim, kEmulated, kHardware };

// "sim", "emulated", "hardware".
constexpr const char* device_backend_name(DeviceBackend b) noexcept {
  return b == DeviceBackend::kSim ? "sim" : b == DeviceBackend::kEmulated ? "emulated" : "hardware";
}
const char* device_state_name(DeviceState s);

// A fault as a value: a code (device-specific, 0 = none) and a static description.
struct Fault {
  uint32_t code = 0;
  const char* what = "";  // static string, never owned
  [[nodiscard]] bool any() const { return code != 0; }
};

class Device {
 public:
  virtual ~Device() = default;
  virtual const char* name() const noexcept = 0;
  virtual void configure() = 0;
  virtual void activate() = 0;
  // Safe stop: zero torque/current, then inactive. Never throws.
  virtual void deactivate() noexcept = 0;
  [[nodiscard]] virtual DeviceState state() const noexcept = 0;
  [[nodiscard]] virtual Fault fault() const noexcept = 0;
  // Attempts recovery from Fault; returns true when the device is back to Inactive.
  virtual bool clear_fault() noexcept = 0;
};

}  // namespace openmaster::devices
