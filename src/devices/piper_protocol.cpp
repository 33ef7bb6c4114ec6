#include "devices/piper_protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace openmaster::devices::piper {

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

int32_t be_i32(const std::array<uint8_t, 8>& d, int at) {
  const uint32_t u = (static_cast<uint32_t>(d[at]) << 24) |
                     (static_cast<uint32_t>(d[at + 1]) << 16) |
                     (static_cast<uint32_t>(d[at + 2]) << 8) | static_cast<uint32_t>(d[at + 3]);
  return static_cast<int32_t>(u);
}
int16_t be_i16(const std::array<uint8_t, 8>& d, int at) {
  return static_cast<int16_t>((static_cast<uint16_t>(d[at]) << 8) | d[at + 1]);
}
uint16_t be_u16(const std::array<uint8_t, 8>& d, int at) {
  return static_cast<uint16_t>((static_cast<uint16_t>(d[at]) << 8) | d[at + 1]);
}
void put_i32(std::array<uint8_t, 8>& d, int at, int32_t v) {
  const auto u = static_cast<uint32_t>(v);
  d[at] = static_cast<uint8_t>(u >> 24);
  d[at + 1] = static_cast<uint8_t>(u >> 16);
  d[at + 2] = static_cast<uint8_t>(u >> 8);
  d[at + 3] = static_cast<uint8_t>(u);
}
void put_u16(std::array<uint8_t, 8>& d, int at, uint16_t v) {
  d[at] = static_cast<uint8_t>(v >> 8);
  d[at + 1] = static_cast<uint8_t>(v);
}
// Saturating round of a scaled value to an integer type range.
int64_t sat_round(double x, int64_t lo, int64_t hi) {
  if (!std::isfinite(x)) return 0;
  const double r = std::round(x);
  if (r < static_cast<double>(lo)) return lo;
  if (r > static_cast<double>(hi)) return hi;
  return static_cast<int64_t>(r);
}
bool parse_uint(std::string_view s, std::size_t& pos, int& out) {
  const std::size_t start = pos;
  long v = 0;
  while (pos < s.size() && s[pos] >= '0' && s[pos] <= '9' && pos - start < 6) {
    v = v * 10 + (s[pos] - '0');
    ++pos;
  }
  if (pos == start) return false;
  out = static_cast<int>(v);
  return true;
}
}  // namespace

std::optional<FirmwareVersion> parse_firmware_version(std::string_view text) {
  for (std::size_t at = text.find("S-V"); at != std::string_view::npos;
       at = text.find("S-V", at + 1)) {
    std::size_t pos = at + 3;
    FirmwareVersion v;
    if (!parse_uint(text, pos, v.major)) continue;
    if (pos >= text.size() || text[pos] != '.') continue;
    ++pos;
    if (!parse_uint(text, pos, v.minor)) continue;
    if (pos >= text.size() || text[pos] != '-') continue;
    ++pos;
    if (!parse_uint(text, pos, v.build)) continue;
    return v;
  }
  return std::nullopt;
}

MitBand mit_band(const FirmwareVersion& v) {
  if (v <= FirmwareVersion{1, 8, 2}) return MitBand::kDefault;
  if (v <= FirmwareVersion{1, 8, 7}) return MitBand::kV183;
  return MitBand::kV188;
}

const char* mit_band_name(MitBand b) {
  switch (b) {
    case MitBand::kDefault:
      return "default(<=S-V1.8-2, 8-bit+CRC, J1-3 x4 on host)";
    case MitBand::kV183:
      return "v183(S-V1.8-3..7, 8-bit+CRC)";
    case MitBand::kV188:
      return "v188(>=S-V1.8-8, 12-bit)";
  }
  return "unknown";
}

MitCodec make_mit_codec(const FirmwareVersion& v, Variant variant, bool round_to_nearest) {
  MitCodec c;
  c.band = mit_band(v);
  c.round_to_nearest = round_to_nearest;
  const double j13 = c.band == MitBand::kDefault ? 4.0 : 1.0;  // b·c on J1–3
  c.torque_divisor = {j13, j13, j13, 0.813252, 0.813252, 0.813252};
  c.flip = {};
  if (v < FirmwareVersion{1, 7, 3}) {
    c.flip = {true, true, false, true, false, true};  // joints 1, 2, 4, 6 reversed
  } else if (variant == Variant::kPiperX && v == FirmwareVersion{1, 8, 8}) {
    c.flip[3] = true;  // PiPER-X S-V1.8-8: joints 4, 5 reversed (fixed in S-V1.8-9)
    c.flip[4] = true;
  }
  return c;
}

uint32_t float_to_uint(double x, double lo, double hi, int bits, bool round_to_nearest) {
  const double max_code = static_cast<double>((1U << bits) - 1U);
  if (!std::isfinite(x)) x = 0.0;
  x = std::clamp(x, lo, hi);
  double u = (x - lo) * max_code / (hi - lo);
  u = round_to_nearest ? std::round(u) : std::trunc(u);
  u = std::clamp(u, 0.0, max_code);
  return static_cast<uint32_t>(u);
}

double uint_to_float(uint32_t u, double lo, double hi, int bits) {
  const double max_code = static_cast<double>((1U << bits) - 1U);
  return static_cast<double>(u) * (hi - lo) / max_code + lo;
}

double mit_wire_torque(uint32_t t, MitBand band) {
  const bool wide = band == MitBand::kV188;
  const double lim = wide ? 16.0 : 8.0;
  return uint_to_float(t, -lim, lim, wide ? 12 : 8);
}

CanFrame encode_mit(int joint, const MitJointCommand& cmd, const MitCodec& codec) {
  const auto j = static_cast<std::size_t>(std::clamp(joint, 0, kArmJoints - 1));
  const double s = codec.flip[j] ? -1.0 : 1.0;
  const bool r = codec.round_to_nearest;
  const uint32_t p = float_to_uint(s * cmd.p_des_rad, kPMin, kPMax, 16, r);
  const uint32_t v = float_to_uint(s * cmd.v_des_rad_s, kVMin, kVMax, 12, r);
  const uint32_t kp = float_to_uint(cmd.kp, kKpMin, kKpMax, 12, r);
  const uint32_t kd = float_to_uint(cmd.kd, kKdMin, kKdMax, 12, r);
  const double lim = codec.wire_torque_limit();
  const double wire_t = s * cmd.tau_ff_nm / codec.torque_divisor[j];
  const uint32_t t = float_to_uint(wire_t, -lim, lim, codec.torque_bits(), r);
  std::array<uint8_t, 8> d{};
  d[0] = static_cast<uint8_t>(p >> 8);
  d[1] = static_cast<uint8_t>(p);
  d[2] = static_cast<uint8_t>(v >> 4);
  d[3] = static_cast<uint8_t>(((v & 0xF) << 4) | (kp >> 8));
  d[4] = static_cast<uint8_t>(kp);
  d[5] = static_cast<uint8_t>(kd >> 4);
  if (codec.band == MitBand::kV188) {
    d[6] = static_cast<uint8_t>(((kd & 0xF) << 4) | (t >> 8));
    d[7] = static_cast<uint8_t>(t);
  } else {
    d[6] = static_cast<uint8_t>(((kd & 0xF) << 4) | (t >> 4));
    const uint8_t crc =
        static_cast<uint8_t>((d[0] ^ d[1] ^ d[2] ^ d[3] ^ d[4] ^ d[5] ^ d[6]) & 0x0F);
    d[7] = static_cast<uint8_t>(((t & 0xF) << 4) | crc);
  }
  return make_frame(kIdMitBase + static_cast<uint32_t>(j), d);
}

bool decode_mit(const CanFrame& f, MitBand band, int& joint, MitWire& out) {
  if (!f.is_standard_data(8) || f.id < kIdMitBase || f.id >= kIdMitBase + kArmJoints) return false;
  joint = static_cast<int>(f.id - kIdMitBase);
  const auto& d = f.data;
  out.p = (static_cast<uint32_t>(d[0]) << 8) | d[1];
  out.v = (static_cast<uint32_t>(d[2]) << 4) | (d[3] >> 4);
  out.kp = (static_cast<uint32_t>(d[3] & 0xF) << 8) | d[4];
  out.kd = (static_cast<uint32_t>(d[5]) << 4) | (d[6] >> 4);
  if (band == MitBand::kV188) {
    out.t = (static_cast<uint32_t>(d[6] & 0xF) << 8) | d[7];
    out.crc_ok = true;
  } else {
    out.t = (static_cast<uint32_t>(d[6] & 0xF) << 4) | (d[7] >> 4);
    const uint8_t crc =
        static_cast<uint8_t>((d[0] ^ d[1] ^ d[2] ^ d[3] ^ d[4] ^ d[5] ^ d[6]) & 0x0F);
    out.crc_ok = crc == (d[7] & 0x0F);
  }
  return true;
}

CanFrame encode_firmware_query() { return make_frame(kIdFirmware, {0x01, 0, 0, 0, 0, 0, 0, 0}); }

CanFrame encode_enable(bool enable, uint8_t motor) {
  return make_frame(kIdMotorEnable,
                    {motor, static_cast<uint8_t>(enable ? 0x02 : 0x01), 0, 0, 0, 0, 0, 0});
}

CanFrame encode_mit_mode(const MitCodec& codec, uint8_t install_position) {
  return make_frame(kIdMotionCtrl2,
                    {0x01, codec.mode_byte(), 0x00, 0xAD, 0x00, install_position, 0, 0});
}

CanFrame encode_estop() { return make_frame(kIdMotionCtrl1, {0x01, 0, 0, 0, 0, 0, 0, 0}); }
CanFrame encode_resume() { return make_frame(kIdMotionCtrl1, {0x02, 0, 0, 0, 0, 0, 0, 0}); }

CanFrame encode_collision_level(const std::array<uint8_t, kArmJoints>& level) {
  std::array<uint8_t, 8> d{};
  for (std::size_t j = 0; j < kArmJoints; ++j) d[j] = std::min<uint8_t>(level[j], 8);
  return make_frame(kIdCollisionSet, d);
}

CanFrame encode_collision_query() { return make_frame(kIdParamQuery, {0x02, 0, 0, 0, 0, 0, 0, 0}); }

FrameKind decode_feedback(const CanFrame& f, FeedbackImage& image, int& index) {
  index = 0;
  const uint32_t id = f.id;
  const bool known = id == kIdArmStatus ||
                     (id >= kIdJointAngleBase && id < kIdJointAngleBase + 3) ||
                     (id >= kIdHighSpeedBase && id < kIdHighSpeedBase + kArmJoints) ||
                     (id >= kIdLowSpeedBase && id < kIdLowSpeedBase + kArmJoints) ||
                     id == kIdFirmware || id == kIdCollisionReport;
  if (f.extended() || f.error()) return FrameKind::kUnknown;
  if (!known) return FrameKind::kUnknown;
  if (id == kIdFirmware) {
    if (f.rtr() || f.dlc == 0 || f.dlc > 8) return FrameKind::kMalformed;
    if (image.firmware_len + f.dlc > image.firmware_text.size()) {
      // keep the newest half so a version string straddling the cut is still found
      const std::size_t keep = image.firmware_text.size() / 2;
      std::memmove(image.firmware_text.data(),
                   image.firmware_text.data() + (image.firmware_len - keep), keep);
      image.firmware_len = keep;
    }
    for (uint8_t i = 0; i < f.dlc; ++i) {
      image.firmware_text[image.firmware_len++] = static_cast<char>(f.data[i]);
    }
    return FrameKind::kFirmware;
  }
  if (!f.is_standard_data(8)) return FrameKind::kMalformed;
  const auto& d = f.data;
  if (id == kIdArmStatus) {
    ArmStatusFrame& s = image.status;
    s.ctrl_mode = d[0];
    s.arm_status = d[1];
    s.mode_feedback = d[2];
    s.teach_status = d[3];
    s.motion_status = d[4];
    s.trajectory_index = d[5];
    s.limit_bits = d[6];
    s.comm_bits = d[7];
    image.status_stamp_ns = f.stamp_ns;
    return FrameKind::kArmStatus;
  }
  if (id >= kIdJointAngleBase && id < kIdJointAngleBase + 3) {
    index = static_cast<int>(id - kIdJointAngleBase);
    const auto k = static_cast<std::size_t>(index);
    image.angle_rad[2 * k] = be_i32(d, 0) * 1e-3 * kDegToRad;
    image.angle_rad[2 * k + 1] = be_i32(d, 4) * 1e-3 * kDegToRad;
    image.angle_stamp_ns[k] = f.stamp_ns;
    return FrameKind::kJointAngles;
  }
  if (id >= kIdHighSpeedBase && id < kIdHighSpeedBase + kArmJoints) {
    index = static_cast<int>(id - kIdHighSpeedBase);
    const auto k = static_cast<std::size_t>(index);
    HighSpeedFrame& h = image.high[k];
    h.speed_rad_s = be_i16(d, 0) * 1e-3;
    h.current_a = be_i16(d, 2) * 1e-3;
    h.position_rad = be_i32(d, 4) * 1e-3;
    image.high_stamp_ns[k] = f.stamp_ns;
    return FrameKind::kHighSpeed;
  }
  if (id >= kIdLowSpeedBase && id < kIdLowSpeedBase + kArmJoints) {
    index = static_cast<int>(id - kIdLowSpeedBase);
    const auto k = static_cast<std::size_t>(index);
    LowSpeedFrame& l = image.low[k];
    l.bus_voltage_v = be_u16(d, 0) * 0.1;
    l.driver_temperature_c = be_i16(d, 2);
    l.motor_temperature_c = static_cast<int8_t>(d[4]);
    l.status = d[5];
    l.bus_current_a = be_u16(d, 6) * 1e-3;
    image.low_stamp_ns[k] = f.stamp_ns;
    return FrameKind::kLowSpeed;
  }
  // 0x47B collision-protection report
  for (std::size_t j = 0; j < kArmJoints; ++j) image.collision_level[j] = d[j];
  image.collision_stamp_ns = f.stamp_ns;
  return FrameKind::kCollision;
}

CanFrame encode_arm_status(const ArmStatusFrame& s) {
  return make_frame(kIdArmStatus, {s.ctrl_mode, s.arm_status, s.mode_feedback, s.teach_status,
                                   s.motion_status, s.trajectory_index, s.limit_bits, s.comm_bits});
}

CanFrame encode_joint_angles(int pair, double a_rad, double b_rad) {
  std::array<uint8_t, 8> d{};
  constexpr int64_t lo = INT32_MIN, hi = INT32_MAX;
  put_i32(d, 0, static_cast<int32_t>(sat_round(a_rad / kDegToRad * 1e3, lo, hi)));
  put_i32(d, 4, static_cast<int32_t>(sat_round(b_rad / kDegToRad * 1e3, lo, hi)));
  return make_frame(kIdJointAngleBase + static_cast<uint32_t>(std::clamp(pair, 0, 2)), d);
}

CanFrame encode_high_speed(int joint, const HighSpeedFrame& h) {
  std::array<uint8_t, 8> d{};
  const auto sp = static_cast<int16_t>(sat_round(h.speed_rad_s * 1e3, INT16_MIN, INT16_MAX));
  const auto cu = static_cast<int16_t>(sat_round(h.current_a * 1e3, INT16_MIN, INT16_MAX));
  put_u16(d, 0, static_cast<uint16_t>(sp));
  put_u16(d, 2, static_cast<uint16_t>(cu));
  put_i32(d, 4, static_cast<int32_t>(sat_round(h.position_rad * 1e3, INT32_MIN, INT32_MAX)));
  return make_frame(kIdHighSpeedBase + static_cast<uint32_t>(std::clamp(joint, 0, 5)), d);
}

CanFrame encode_low_speed(int joint, const LowSpeedFrame& l) {
  std::array<uint8_t, 8> d{};
  put_u16(d, 0, static_cast<uint16_t>(sat_round(l.bus_voltage_v * 10.0, 0, UINT16_MAX)));
  put_u16(d, 2,
          static_cast<uint16_t>(
              static_cast<int16_t>(sat_round(l.driver_temperature_c, INT16_MIN, INT16_MAX))));
  d[4] = static_cast<uint8_t>(static_cast<int8_t>(sat_round(l.motor_temperature_c, -128, 127)));
  d[5] = l.status;
  put_u16(d, 6, static_cast<uint16_t>(sat_round(l.bus_current_a * 1e3, 0, UINT16_MAX)));
  return make_frame(kIdLowSpeedBase + static_cast<uint32_t>(std::clamp(joint, 0, 5)), d);
}

}  // namespace openmaster::devices::piper
