#include "devices/mf4005_protocol.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::devices::mf4005 {

namespace {
int16_t le_i16(const std::array<uint8_t, 8>& d, int at) {
  return static_cast<int16_t>(static_cast<uint16_t>(d[at]) |
                              static_cast<uint16_t>(static_cast<uint16_t>(d[at + 1]) << 8));
}
uint16_t le_u16(const std::array<uint8_t, 8>& d, int at) {
  return static_cast<uint16_t>(static_cast<uint16_t>(d[at]) |
                               static_cast<uint16_t>(static_cast<uint16_t>(d[at + 1]) << 8));
}
void put_u16(std::array<uint8_t, 8>& d, int at, uint16_t v) {
  d[at] = static_cast<uint8_t>(v);
  d[at + 1] = static_cast<uint8_t>(v >> 8);
}
int64_t sat(double x, int64_t lo, int64_t hi) {
  if (!std::isfinite(x)) return 0;
  return static_cast<int64_t>(
      std::clamp(std::round(x), static_cast<double>(lo), static_cast<double>(hi)));
}
}  // namespace

CanFrame encode_simple(uint8_t cmd, uint8_t motor_id) {
  return make_frame(kCommandBase + motor_id, {cmd, 0, 0, 0, 0, 0, 0, 0});
}

int16_t iq_to_lsb(double iq_a) {
  return static_cast<int16_t>(sat(iq_a / kAmpsPerLsb, -kIqCommandLimit, kIqCommandLimit));
}

CanFrame encode_torque(uint8_t motor_id, double iq_a) {
  std::array<uint8_t, 8> d{kCmdTorque, 0, 0, 0, 0, 0, 0, 0};
  put_u16(d, 4, static_cast<uint16_t>(iq_to_lsb(iq_a)));
  return make_frame(kCommandBase + motor_id, d);
}

const char* status_layout_name(StatusLayout layout) {
  switch (layout) {
    case StatusLayout::kV236:
      return "v236";
    case StatusLayout::kV235:
      return "v235";
    case StatusLayout::kAuto:
      return "auto";
  }
  return "?";
}

bool decode_reply(const CanFrame& f, uint8_t motor_id, uint32_t reply_base, StatusLayout layout,
                  Reply& out) {
  if (!f.is_standard_data(8) || f.id != reply_base + motor_id) return false;
  const auto& d = f.data;
  Reply r;
  r.command = d[0];
  switch (d[0]) {
    case kCmdReadStatus2:
    case 0xA0:
    case kCmdTorque:
    case 0xA2:
    case 0xA3:
    case 0xA4:
    case 0xA5:
    case 0xA6:
    case 0xA7:
    case 0xA8:
      r.has_common = true;
      r.temperature_c = static_cast<int8_t>(d[1]);
      r.iq_a = le_i16(d, 2) * kAmpsPerLsb;
      r.speed_dps = le_i16(d, 4);
      r.encoder = le_u16(d, 6);
      break;
    case kCmdReadStatus1:
    case kCmdClearErrors:
      r.has_status = true;
      r.temperature_c = static_cast<int8_t>(d[1]);
      if (layout == StatusLayout::kV236) {
        r.bus_voltage_v = le_i16(d, 2) * 0.01;
        r.bus_current_a = le_i16(d, 4) * 0.01;
        r.motor_off = d[6] == 0x10;
      } else {
        r.bus_voltage_v = le_u16(d, 2) * 0.1;
      }
      r.error_bits = d[7];
      break;
    case kCmdReadMultiTurn: {
      r.has_multi_turn = true;
      uint64_t u = 0;
      for (int i = 7; i >= 1; --i) u = (u << 8) | d[static_cast<std::size_t>(i)];
      // sign-extend 56 → 64 bit
      if ((u & (uint64_t{1} << 55)) != 0) u |= uint64_t{0xFF} << 56;
      r.multi_turn_centideg = static_cast<int64_t>(u);
      break;
    }
    case kCmdMotorOff:
    case kCmdMotorStop:
    case kCmdMotorOn:
    case kCmdReadEncoder:
    case 0x9D:
    case 0x8C:
      break;
    default:
      return false;
  }
  out = r;
  return true;
}

CanFrame encode_common_reply(uint32_t reply_id, uint8_t cmd, double temperature_c, double iq_a,
                             double speed_dps, uint16_t encoder) {
  std::array<uint8_t, 8> d{cmd};
  d[1] = static_cast<uint8_t>(static_cast<int8_t>(sat(temperature_c, -128, 127)));
  put_u16(d, 2,
          static_cast<uint16_t>(static_cast<int16_t>(sat(iq_a / kAmpsPerLsb, -32768, 32767))));
  put_u16(d, 4, static_cast<uint16_t>(static_cast<int16_t>(sat(speed_dps, -32768, 32767))));
  put_u16(d, 6, encoder);
  return make_frame(reply_id, d);
}

CanFrame encode_status1_reply(uint32_t reply_id, uint8_t cmd, StatusLayout layout,
                              double temperature_c, double voltage_v, double current_a,
                              bool motor_off, uint8_t errors) {
  std::array<uint8_t, 8> d{cmd};
  d[1] = static_cast<uint8_t>(static_cast<int8_t>(sat(temperature_c, -128, 127)));
  if (layout == StatusLayout::kV236) {
    put_u16(d, 2,
            static_cast<uint16_t>(static_cast<int16_t>(sat(voltage_v * 100.0, -32768, 32767))));
    put_u16(d, 4,
            static_cast<uint16_t>(static_cast<int16_t>(sat(current_a * 100.0, -32768, 32767))));
    d[6] = motor_off ? 0x10 : 0x00;
  } else {
    put_u16(d, 2, static_cast<uint16_t>(sat(voltage_v * 10.0, 0, 65535)));
  }
  d[7] = errors;
  return make_frame(reply_id, d);
}

CanFrame encode_multi_turn_reply(uint32_t reply_id, int64_t centideg) {
  std::array<uint8_t, 8> d{kCmdReadMultiTurn};
  auto u = static_cast<uint64_t>(centideg);
  for (int i = 1; i <= 7; ++i) {
    d[static_cast<std::size_t>(i)] = static_cast<uint8_t>(u);
    u >>= 8;
  }
  return make_frame(reply_id, d);
}

CanFrame encode_echo(uint32_t reply_id, uint8_t cmd) {
  return make_frame(reply_id, {cmd, 0, 0, 0, 0, 0, 0, 0});
}

}  // namespace openmaster::devices::mf4005
