#pragma once
// PiPER CAN protocol: IDs, frame encoders and decoders (reference: hardware-protocols.md §1).
// Classic CAN, standard IDs, DLC 8, 1 Mbit/s; every PiPER multi-byte field is big-endian.
// Pure functions and small value types, no I/O: shared by the driver (piper_arm.hpp), the
// emulator (emulator_piper.hpp), the unit tests and the fuzz target.

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "devices/can_bus.hpp"
#include "devices/leader_arm.hpp"

namespace openmaster::devices::piper {

inline constexpr uint32_t kIdMotionCtrl1 = 0x150;  // e-stop / resume
inline constexpr uint32_t kIdMotionCtrl2 = 0x151;  // ctrl mode, move mode, MIT flag
inline constexpr uint32_t kIdMitBase = 0x15A;      // MIT command J1 … J6 = 0x15A … 0x15F
inline constexpr uint32_t kIdArmStatus = 0x2A1;
inline constexpr uint32_t kIdJointAngleBase = 0x2A5;  // 0x2A5 J1/J2, 0x2A6 J3/J4, 0x2A7 J5/J6
inline constexpr uint32_t kIdHighSpeedBase = 0x251;   // J1 … J6 = 0x251 … 0x256
inline constexpr uint32_t kIdLowSpeedBase = 0x261;    // J1 … J6 = 0x261 … 0x266
inline constexpr uint32_t kIdMotorEnable = 0x471;
inline constexpr uint32_t kIdParamQuery = 0x477;
inline constexpr uint32_t kIdCollisionSet = 0x47A;
inline constexpr uint32_t kIdCollisionReport = 0x47B;
inline constexpr uint32_t kIdFirmware = 0x4AF;

// ---------------------------------------------------------------------------------------------
// Firmware version "S-V<major>.<minor>-<build>", e.g. S-V1.8-8.
struct FirmwareVersion {
  int major = 0;
  int minor = 0;
  int build = 0;
  friend auto operator<=>(const FirmwareVersion&, const FirmwareVersion&) = default;
};
// Finds the first "S-V<d+>.<d+>-<d+>" in `text` (the concatenated ASCII of the 0x4AF replies).
std::optional<FirmwareVersion> parse_firmware_version(std::string_view text);

// MIT encoding generation (the "firmware bands" of §1.4).
enum class MitBand : uint8_t {
  kDefault,  // ≤ S-V1.8-2: 8-bit torque + CRC, mode 0x04, host divides J1–3 by 4
  kV183,     // S-V1.8-3 … S-V1.8-7: 8-bit torque + CRC, mode 0x04, master applies the ×4
  kV188,     // ≥ S-V1.8-8: 12-bit torque, no CRC, mode 0x06
};
MitBand mit_band(const FirmwareVersion& v);
const char* mit_band_name(MitBand b);

enum class Variant : uint8_t { kPiper, kPiperX };

// Everything the MIT encoder needs, derived once from the firmware version.
struct MitCodec {
  MitBand band = MitBand::kV188;
  // wire torque = physical torque / divisor (per joint)
  std::array<double, kArmJoints> torque_divisor{1, 1, 1, 0.813252, 0.813252, 0.813252};
  // joints whose MIT position/velocity/torque act reversed on this firmware
  std::array<bool, kArmJoints> flip{};
  bool round_to_nearest = true;  // false: truncation (bit-identical to the vendor SDK)
  [[nodiscard]] int torque_bits() const { return band == MitBand::kV188 ? 12 : 8; }
  [[nodiscard]] double wire_torque_limit() const { return band == MitBand::kV188 ? 16.0 : 8.0; }
  [[nodiscard]] uint8_t mode_byte() const { return band == MitBand::kV188 ? 0x06 : 0x04; }
  // Largest physical torque the frame can carry on joint j, N·m.
  [[nodiscard]] double physical_limit_nm(int j) const {
    return wire_torque_limit() * torque_divisor[static_cast<std::size_t>(j)];
  }
};
MitCodec make_mit_codec(const FirmwareVersion& v, Variant variant, bool round_to_nearest);

// Field ranges (fixed by the protocol).
inline constexpr double kPMin = -12.5, kPMax = 12.5;  // rad
inline constexpr double kVMin = -45.0, kVMax = 45.0;  // rad/s
inline constexpr double kKpMin = 0.0, kKpMax = 500.0;
inline constexpr double kKdMin = -5.0, kKdMax = 5.0;

// x ∈ [lo, hi] → unsigned integer of `bits` (clamped first).
uint32_t float_to_uint(double x, double lo, double hi, int bits, bool round_to_nearest);
double uint_to_float(uint32_t u, double lo, double hi, int bits);

struct MitJointCommand {
  double p_des_rad = 0.0;
  double v_des_rad_s = 0.0;
  double kp = 0.0;         // N·m/rad
  double kd = 0.0;         // N·m·s/rad
  double tau_ff_nm = 0.0;  // physical joint torque, N·m
};
// One MIT frame (ID 0x15A + joint) for joint 0…5.
CanFrame encode_mit(int joint, const MitJointCommand& cmd, const MitCodec& codec);

// Raw content of one MIT frame as the arm decodes it (wire units).
struct MitWire {
  uint32_t p = 0, v = 0, kp = 0, kd = 0, t = 0;
  bool crc_ok = true;
};
// Decodes a MIT frame of the given band; false if the frame is not a MIT frame (ID/DLC).
bool decode_mit(const CanFrame& f, MitBand band, int& joint, MitWire& out);
// Wire torque value (N·m, before the divisor) of a decoded code.
double mit_wire_torque(uint32_t t, MitBand band);

// Command frames.
CanFrame encode_firmware_query();
CanFrame encode_enable(bool enable, uint8_t motor = 7);  // 7 = all joint motors
CanFrame encode_mit_mode(const MitCodec& codec, uint8_t install_position);
CanFrame encode_estop();   // 0x150 byte0 = 0x01: stop, descend slowly
CanFrame encode_resume();  // 0x150 byte0 = 0x02: arm loses power and falls, clears errors
CanFrame encode_collision_level(const std::array<uint8_t, kArmJoints>& level);  // 0 off, 1–8
CanFrame encode_collision_query();  // 0x477 byte0 = 0x02 → 0x47B

// ---------------------------------------------------------------------------------------------
// Feedback frames (wire layout §1.5).
struct ArmStatusFrame {
  uint8_t ctrl_mode = 0;
  uint8_t arm_status = 0;  // 0 normal, 1 e-stop, … (§1.5.1)
  uint8_t mode_feedback = 0;
  uint8_t teach_status = 0;
  uint8_t motion_status = 0;
  uint8_t trajectory_index = 0;
  uint8_t limit_bits = 0;  // bit n: joint n+1 angle limit exceeded
  uint8_t comm_bits = 0;   // bit n: joint n+1 communication error
};
struct HighSpeedFrame {
  double speed_rad_s = 0.0;
  double current_a = 0.0;  // signed
  double position_rad = 0.0;
};
namespace low_speed_bits {
inline constexpr uint8_t kUnderVoltage = 1U << 0;
inline constexpr uint8_t kMotorOverTemp = 1U << 1;
inline constexpr uint8_t kOverCurrent = 1U << 2;
inline constexpr uint8_t kDriverOverTemp = 1U << 3;
inline constexpr uint8_t kCollision = 1U << 4;
inline constexpr uint8_t kDriverError = 1U << 5;
inline constexpr uint8_t kEnabled = 1U << 6;
inline constexpr uint8_t kStall = 1U << 7;
}  // namespace low_speed_bits
struct LowSpeedFrame {
  double bus_voltage_v = 0.0;
  double driver_temperature_c = 0.0;
  double motor_temperature_c = 0.0;
  uint8_t status = 0;  // low_speed_bits
  double bus_current_a = 0.0;
};

enum class FrameKind : uint8_t {
  kUnknown,    // not a feedback ID this decoder handles
  kMalformed,  // a known ID with wrong DLC / flags
  kArmStatus,
  kJointAngles,
  kHighSpeed,
  kLowSpeed,
  kFirmware,
  kCollision,
};

// Decoded feedback frames accumulate here. index = joint (0…5) or angle-frame (0…2).
struct FeedbackImage {
  ArmStatusFrame status;
  std::array<double, kArmJoints> angle_rad{};  // from 0x2A5–0x2A7 (0.001°)
  std::array<HighSpeedFrame, kArmJoints> high{};
  std::array<LowSpeedFrame, kArmJoints> low{};
  std::array<uint8_t, kArmJoints> collision_level{};
  // stamps of the last frame of each kind, ns (−1: never)
  int64_t status_stamp_ns = -1;
  std::array<int64_t, 3> angle_stamp_ns{-1, -1, -1};
  std::array<int64_t, kArmJoints> high_stamp_ns{-1, -1, -1, -1, -1, -1};
  std::array<int64_t, kArmJoints> low_stamp_ns{-1, -1, -1, -1, -1, -1};
  int64_t collision_stamp_ns = -1;
  // firmware ASCII accumulation (0x4AF)
  std::array<char, 64> firmware_text{};
  std::size_t firmware_len = 0;
};

// Decodes one received frame into `image`. Returns what it was; kMalformed and kUnknown leave
// `image` untouched (apart from nothing). `index` gets the joint / angle-frame index.
FrameKind decode_feedback(const CanFrame& f, FeedbackImage& image, int& index);

// Encoders for the emulator and tests (inverse of the decoders above).
CanFrame encode_arm_status(const ArmStatusFrame& s);
CanFrame encode_joint_angles(int pair, double a_rad, double b_rad);  // pair 0…2
CanFrame encode_high_speed(int joint, const HighSpeedFrame& h);
CanFrame encode_low_speed(int joint, const LowSpeedFrame& l);

// Drive torque constant (output torque per drive current), N·m/A: SDK coefficient ×4 on J1–3.
inline constexpr std::array<double, kArmJoints> kTorqueConstantNmPerA{
    1.18125 * 4.0, 1.18125 * 4.0, 1.18125 * 4.0, 0.95844, 0.95844, 0.95844};

}  // namespace openmaster::devices::piper
