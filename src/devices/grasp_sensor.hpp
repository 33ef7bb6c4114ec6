#pragma once
// Continuously sensed grasp: a magnetic rotary encoder on the geared lever shaft (AS5600 read
// by a XIAO nRF52840 over USB serial on the console). Reports the raw shaft angle.

#include <cstdint>

#include "devices/device.hpp"

namespace openmaster::devices {

struct GraspSample {
  int64_t stamp_ns = -1;   // host clock when the sample arrived, ns (−1: none yet)
  double angle_deg = 0.0;  // raw shaft angle in [0, 360), deg (wraps at the seam)
  uint64_t count = 0;      // samples received since activate() (for rate measurement)
};

class GraspSensor : public Device {
 public:
  // Latest sample. False if none has arrived since activate().
  [[nodiscard]] virtual bool read(GraspSample& out) noexcept = 0;
};

}  // namespace openmaster::devices
