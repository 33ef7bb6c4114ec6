#pragma once
// Foot-pedal clutch: raw pressed/released transitions with timestamps (debounce is the
// leader's job, so the raw edges stay visible for analysis).

#include <cstdint>

#include "devices/device.hpp"

namespace openmaster::devices {

struct PedalEvent {
  int64_t stamp_ns = 0;  // host (or kernel) clock of the transition, ns
  bool pressed = false;
};

class ClutchPedal : public Device {
 public:
  // Pops the next pending transition. False when none is pending.
  [[nodiscard]] virtual bool poll(PedalEvent& out) noexcept = 0;
  // Current raw level as last reported by the device.
  [[nodiscard]] virtual bool pressed() const noexcept = 0;
};

}  // namespace openmaster::devices
