#include "devices/can_bus.hpp"

namespace openmaster::devices {

CanFrame make_frame(uint32_t id, std::array<uint8_t, 8> data) {
  CanFrame f;
  f.id = id & kCanStandardIdMask;
  f.dlc = 8;
  f.data = data;
  return f;
}

bool can_filter_match(std::span<const CanFilter> filters, const CanFrame& f) {
  if (filters.empty() || f.error()) return true;
  for (const CanFilter& flt : filters) {
    if (flt.extended != f.extended()) continue;
    if ((f.id & flt.mask) == (flt.id & flt.mask)) return true;
  }
  return false;
}

const char* can_bus_state_name(CanBusState s) {
  switch (s) {
    case CanBusState::kErrorActive:
      return "error-active";
    case CanBusState::kErrorWarning:
      return "error-warning";
    case CanBusState::kErrorPassive:
      return "error-passive";
    case CanBusState::kBusOff:
      return "bus-off";
    case CanBusState::kDown:
      return "down";
  }
  return "unknown";
}

}  // namespace openmaster::devices
