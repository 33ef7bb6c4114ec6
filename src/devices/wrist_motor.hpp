#pragma once
// One direct-drive wrist axis (LK MF4005-class servo) driven by a current (iq) command.

#include <cstdint>

#include "devices/device.hpp"

namespace openmaster::devices {

struct WristFeedback {
  int64_t stamp_ns = -1;        // host clock when the reply arrived, ns (−1: none yet)
  double angle_rad = 0.0;       // multi-turn shaft angle, motor sign, rad
  double velocity_rad_s = 0.0;  // rad/s
  double current_a = 0.0;       // drive-reported current, A (≈ 0.631 × commanded on the MF4005)
  double temperature_c = 0.0;   // motor temperature reported by the drive, °C
  uint8_t error_bits = 0;       // drive error state (0 = none)
};

class WristMotor : public Device {
 public:
  [[nodiscard]] virtual bool read(WristFeedback& out) noexcept = 0;
  // Commanded current in A (motor sign); the driver clamps to its limit. False if not active.
  [[nodiscard]] virtual bool write_current(double current_a) noexcept = 0;
};

}  // namespace openmaster::devices
