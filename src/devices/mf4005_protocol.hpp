#pragma once
// LK (LingKong) MF-series CAN protocol as used by the MF4005 wrist servos (reference:
// hardware-protocols.md §3). Standard IDs, DLC 8, little-endian fields. Command ID 0x140 + id;
// the reply ID is 0x140 + id (protocol V2.35, what the console's MF4005-V2 units use) or
// 0x180 + id (protocol V2.36) — a per-unit configuration fact. DATA[0] of a reply echoes the
// command byte.

#include <cstdint>

#include "devices/can_bus.hpp"

namespace openmaster::devices::mf4005 {

inline constexpr uint32_t kCommandBase = 0x140;
inline constexpr uint8_t kCmdMotorOff = 0x80;     // disable; clears multi-turn count
inline constexpr uint8_t kCmdMotorStop = 0x81;    // stop, keep state
inline constexpr uint8_t kCmdMotorOn = 0x88;      // run
inline constexpr uint8_t kCmdReadEncoder = 0x90;  // encoder / raw / offset
inline constexpr uint8_t kCmdReadMultiTurn = 0x92;
inline constexpr uint8_t kCmdReadStatus1 = 0x9A;  // temperature, voltage, errors
inline constexpr uint8_t kCmdClearErrors = 0x9B;
inline constexpr uint8_t kCmdReadStatus2 = 0x9C;  // common reply
inline constexpr uint8_t kCmdTorque = 0xA1;       // iq closed loop

inline constexpr double kAmpsPerLsb = 33.0 / 4096.0;  // MF series iq, command and feedback
inline constexpr int kIqCommandLimit = 2048;          // ±2048 ↔ ±16.5 A

namespace error_bits {
inline constexpr uint8_t kUnderVoltage = 1U << 0;
inline constexpr uint8_t kOverVoltage = 1U << 1;
inline constexpr uint8_t kDriverOverTemp = 1U << 2;
inline constexpr uint8_t kMotorOverTemp = 1U << 3;
inline constexpr uint8_t kOverCurrent = 1U << 4;
inline constexpr uint8_t kShortCircuit = 1U << 5;
inline constexpr uint8_t kStall = 1U << 6;
inline constexpr uint8_t kInputTimeout = 1U << 7;
}  // namespace error_bits

// Status-1 layout revision (bytes 2–5 differ; the error byte 7 is common). It goes with the
// protocol generation that also sets the reply ID (hardware-protocols §3.1, §3.4): V2.35 drives
// reply on 0x140 + ID, LK V2.36 (LK236) drives on 0x180 + ID.
enum class StatusLayout : uint8_t {
  kV236,  // LK V2.36: voltage int16 0.01 V, bus current int16 0.01 A, motorState byte 6
  kV235,  // V2.35-era: voltage uint16 0.1 V, no current/motorState
  kAuto,  // configuration only: the layout of the reply ID's generation (layout_for_reply_base)
};

// The status layout of the generation whose replies come on `reply_base` + ID: 0x180 → kV236,
// 0x140 → kV235.
constexpr StatusLayout layout_for_reply_base(uint32_t reply_base) {
  return reply_base == 0x180 ? StatusLayout::kV236 : StatusLayout::kV235;
}
// `layout`, with kAuto resolved from the reply base.
constexpr StatusLayout resolve_layout(StatusLayout layout, uint32_t reply_base) {
  return layout == StatusLayout::kAuto ? layout_for_reply_base(reply_base) : layout;
}
const char* status_layout_name(StatusLayout layout);

// Simple request (all payload bytes 0) of command `cmd` for motor `motor_id` (1…32).
CanFrame encode_simple(uint8_t cmd, uint8_t motor_id);
// Torque (iq) command in A: rounded to the nearest LSB, clamped to ±2048 LSB.
CanFrame encode_torque(uint8_t motor_id, double iq_a);
int16_t iq_to_lsb(double iq_a);

struct Reply {
  uint8_t command = 0;  // echoed DATA[0]
  // common reply (0x9C, 0xA0–0xA8): temperature, iq, speed, encoder
  bool has_common = false;
  double temperature_c = 0.0;
  double iq_a = 0.0;
  double speed_dps = 0.0;  // deg/s
  uint16_t encoder = 0;
  // status 1 (0x9A/0x9B)
  bool has_status = false;
  double bus_voltage_v = 0.0;
  double bus_current_a = 0.0;
  bool motor_off = false;  // motorState 0x10 (V2.36)
  uint8_t error_bits = 0;
  // multi-turn angle (0x92): signed 56 bit, 0.01°/LSB
  bool has_multi_turn = false;
  int64_t multi_turn_centideg = 0;
};

// Decodes a reply from motor `motor_id` whose replies use `reply_base` (0x140 or 0x180).
// False for other IDs, non-data or short frames, or unknown command bytes.
bool decode_reply(const CanFrame& f, uint8_t motor_id, uint32_t reply_base, StatusLayout layout,
                  Reply& out);

// Encoders for the emulator and tests.
CanFrame encode_common_reply(uint32_t reply_id, uint8_t cmd, double temperature_c, double iq_a,
                             double speed_dps, uint16_t encoder);
CanFrame encode_status1_reply(uint32_t reply_id, uint8_t cmd, StatusLayout layout,
                              double temperature_c, double voltage_v, double current_a,
                              bool motor_off, uint8_t errors);
CanFrame encode_multi_turn_reply(uint32_t reply_id, int64_t centideg);
CanFrame encode_echo(uint32_t reply_id, uint8_t cmd);

}  // namespace openmaster::devices::mf4005
