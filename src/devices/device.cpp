#include "devices/device.hpp"

namespace openmaster::devices {

const char* device_state_name(DeviceState s) {
  switch (s) {
    case DeviceState::kUnconfigured:
      return "unconfigured";
    case DeviceState::kInactive:
      return "inactive";
    case DeviceState::kActive:
      return "active";
    case DeviceState::kFault:
      return "fault";
  }
  return "unknown";
}

}  // namespace openmaster::devices
