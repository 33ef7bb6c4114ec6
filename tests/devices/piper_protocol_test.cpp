#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>

#include "devices/piper_protocol.hpp"

namespace openmaster::devices::piper {
namespace {

using Bytes = std::array<uint8_t, 8>;

FirmwareVersion fw(const char* s) {
  auto v = parse_firmware_version(s);
  EXPECT_TRUE(v.has_value()) << s;
  return v.value_or(FirmwareVersion{});
}

TEST(PiperFirmware, ParsesVersionInsideAsciiAndTwoDigitBuilds) {
  EXPECT_EQ(fw("S-V1.8-8"), (FirmwareVersion{1, 8, 8}));
  EXPECT_EQ(fw("xx\x01S-V1.6-3 junk"), (FirmwareVersion{1, 6, 3}));
  EXPECT_EQ(fw("S-V1.8-10"), (FirmwareVersion{1, 8, 10}));     // the 8-char cut would give 1.8-1
  EXPECT_EQ(fw("S-VX S-V2.0-1"), (FirmwareVersion{2, 0, 1}));  // first well-formed occurrence
  EXPECT_FALSE(parse_firmware_version("S-V1.8").has_value());
  EXPECT_FALSE(parse_firmware_version("H-V1.2-3").has_value());
  EXPECT_FALSE(parse_firmware_version("").has_value());
}

TEST(PiperFirmware, BandsFollowTheReferenceTable) {
  EXPECT_EQ(mit_band(fw("S-V1.5-2")), MitBand::kDefault);
  EXPECT_EQ(mit_band(fw("S-V1.8-2")), MitBand::kDefault);
  EXPECT_EQ(mit_band(fw("S-V1.8-3")), MitBand::kV183);
  EXPECT_EQ(mit_band(fw("S-V1.8-7")), MitBand::kV183);
  EXPECT_EQ(mit_band(fw("S-V1.8-8")), MitBand::kV188);
  EXPECT_EQ(mit_band(fw("S-V1.8-10")), MitBand::kV188);
  EXPECT_EQ(mit_band(fw("S-V1.9-0")), MitBand::kV188);
  const MitCodec old = make_mit_codec(fw("S-V1.8-2"), Variant::kPiper, false);
  EXPECT_EQ(old.torque_bits(), 8);
  EXPECT_EQ(old.mode_byte(), 0x04);
  EXPECT_NEAR(old.physical_limit_nm(0), 32.0, 1e-12);  // ±8 wire × 4
  EXPECT_NEAR(old.physical_limit_nm(4), 6.506, 1e-3);
  const MitCodec mid = make_mit_codec(fw("S-V1.8-5"), Variant::kPiper, false);
  EXPECT_NEAR(mid.physical_limit_nm(0), 8.0, 1e-12);
  const MitCodec neu = make_mit_codec(fw("S-V1.8-8"), Variant::kPiper, false);
  EXPECT_EQ(neu.torque_bits(), 12);
  EXPECT_EQ(neu.mode_byte(), 0x06);
  EXPECT_NEAR(neu.physical_limit_nm(1), 16.0, 1e-12);
  EXPECT_NEAR(neu.physical_limit_nm(5), 13.01, 1e-2);
}

TEST(PiperFirmware, SignQuirksByVersionAndVariant) {
  const auto old = make_mit_codec(fw("S-V1.7-2"), Variant::kPiper, true);
  EXPECT_EQ(old.flip, (std::array<bool, 6>{true, true, false, true, false, true}));
  const auto fixed = make_mit_codec(fw("S-V1.7-3"), Variant::kPiper, true);
  EXPECT_EQ(fixed.flip, (std::array<bool, 6>{}));
  const auto x188 = make_mit_codec(fw("S-V1.8-8"), Variant::kPiperX, true);
  EXPECT_EQ(x188.flip, (std::array<bool, 6>{false, false, false, true, true, false}));
  const auto x189 = make_mit_codec(fw("S-V1.8-9"), Variant::kPiperX, true);
  EXPECT_EQ(x189.flip, (std::array<bool, 6>{}));
  const auto base188 = make_mit_codec(fw("S-V1.8-8"), Variant::kPiper, true);
  EXPECT_EQ(base188.flip, (std::array<bool, 6>{}));
}

// Hand-built frames: u = trunc((x − min)(2^bits − 1)/(max − min)), MSB-first packing, CRC =
// XOR of bytes 0–6 (low nibble) on the 8-bit frame.
TEST(PiperMit, ZeroCommandMatchesHandBuiltFrames) {
  const MitJointCommand zero{};
  const auto old_trunc = make_mit_codec(fw("S-V1.8-2"), Variant::kPiper, false);
  CanFrame f = encode_mit(0, zero, old_trunc);
  EXPECT_EQ(f.id, 0x15AU);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data, (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x7F, 0xF7, 0xF7}));
  const auto old_round = make_mit_codec(fw("S-V1.8-2"), Variant::kPiper, true);
  EXPECT_EQ(encode_mit(5, zero, old_round).data,
            (Bytes{0x80, 0x00, 0x80, 0x00, 0x00, 0x80, 0x08, 0x08}));
  EXPECT_EQ(encode_mit(5, zero, old_round).id, 0x15FU);
  const auto new_trunc = make_mit_codec(fw("S-V1.8-8"), Variant::kPiper, false);
  EXPECT_EQ(encode_mit(2, zero, new_trunc).data,
            (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x7F, 0xF7, 0xFF}));
}

TEST(PiperMit, TorqueBandsScaleJ1to3AndJ4to6) {
  // 1 N·m on J1: default band sends 0.25 wire (code 131), v183 sends 1.0 (code 143)
  MitJointCommand c{0.5, -1.0, 0.0, 0.0, 1.0};
  const auto dflt = make_mit_codec(fw("S-V1.8-2"), Variant::kPiper, false);
  EXPECT_EQ(encode_mit(0, c, dflt).data, (Bytes{0x85, 0x1E, 0x7D, 0x20, 0x00, 0x7F, 0xF8, 0x31}));
  const auto v183 = make_mit_codec(fw("S-V1.8-5"), Variant::kPiper, false);
  EXPECT_EQ(encode_mit(0, c, v183).data, (Bytes{0x85, 0x1E, 0x7D, 0x20, 0x00, 0x7F, 0xF8, 0xF1}));
  // 12-bit: J2 1 N·m → 2175 (0x87F); J4 1 N·m → 1/0.813252 wire → 2204 (0x89C)
  const auto v188 = make_mit_codec(fw("S-V1.8-8"), Variant::kPiper, false);
  const MitJointCommand t1{0.0, 0.0, 0.0, 0.0, 1.0};
  EXPECT_EQ(encode_mit(1, t1, v188).data, (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x7F, 0xF8, 0x7F}));
  EXPECT_EQ(encode_mit(3, t1, v188).data, (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x7F, 0xF8, 0x9C}));
  // all fields, rounding (half away from zero: v 2138.5 → 2139 = 0x85B), 12-bit
  const auto v188r = make_mit_codec(fw("S-V1.8-8"), Variant::kPiper, true);
  const MitJointCommand all{1.0, 2.0, 10.0, 0.5, -3.0};
  EXPECT_EQ(encode_mit(0, all, v188r).data,
            (Bytes{0x8A, 0x3D, 0x85, 0xB0, 0x52, 0x8C, 0xC6, 0x80}));
}

TEST(PiperMit, OldFirmwareSignQuirkReversesJoint1Torque) {
  const auto q = make_mit_codec(fw("S-V1.7-2"), Variant::kPiper, false);
  const MitJointCommand c{0.0, 0.0, 0.0, 0.0, 1.0};  // +1 N·m → −0.25 wire → code 123
  EXPECT_EQ(encode_mit(0, c, q).data, (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x7F, 0xF7, 0xB7}));
  int joint = -1;
  MitWire w;
  ASSERT_TRUE(decode_mit(encode_mit(2, c, q), MitBand::kDefault, joint, w));
  EXPECT_EQ(joint, 2);
  EXPECT_GT(mit_wire_torque(w.t, MitBand::kDefault), 0.0);  // J3 not reversed
}

TEST(PiperMit, NoExactZeroTorqueCodeOnEitherFrame) {
  for (MitBand band : {MitBand::kDefault, MitBand::kV188}) {
    const int bits = band == MitBand::kV188 ? 12 : 8;
    const uint32_t mid = (1U << (bits - 1)) - 1;  // 127 or 2047
    const double below = mit_wire_torque(mid, band);
    const double above = mit_wire_torque(mid + 1, band);
    EXPECT_LT(below, 0.0);
    EXPECT_GT(above, 0.0);
    EXPECT_NEAR(above, -below, 1e-12);  // the two codes straddle zero symmetrically
    for (bool rnd : {false, true}) {
      MitCodec c;
      c.band = band;
      c.round_to_nearest = rnd;
      c.torque_divisor = {1, 1, 1, 1, 1, 1};
      int j = 0;
      MitWire w;
      ASSERT_TRUE(decode_mit(encode_mit(0, MitJointCommand{}, c), band, j, w));
      EXPECT_NE(mit_wire_torque(w.t, band), 0.0);
      EXPECT_EQ(w.t, rnd ? mid + 1 : mid);
    }
  }
  EXPECT_NEAR(mit_wire_torque(127, MitBand::kDefault), -0.0314, 1e-4);  // reference: −0.031
}

TEST(PiperMit, RoundTripWithinOneLsbAndCrcCatchesCorruption) {
  for (const char* v : {"S-V1.8-2", "S-V1.8-5", "S-V1.8-8"}) {
    const auto codec = make_mit_codec(fw(v), Variant::kPiper, true);
    for (int j = 0; j < 6; ++j) {
      for (double tau : {-5.0, -0.7, 0.3, 4.9}) {
        const MitJointCommand c{0.3, -2.0, 0.0, 0.2, tau};
        int jj = -1;
        MitWire w;
        const CanFrame f = encode_mit(j, c, codec);
        ASSERT_TRUE(decode_mit(f, codec.band, jj, w));
        EXPECT_TRUE(w.crc_ok);
        EXPECT_EQ(jj, j);
        const double back =
            mit_wire_torque(w.t, codec.band) * codec.torque_divisor[static_cast<std::size_t>(j)];
        const double lsb = 2.0 * codec.wire_torque_limit() / ((1 << codec.torque_bits()) - 1) *
                           codec.torque_divisor[static_cast<std::size_t>(j)];
        EXPECT_NEAR(back, tau, 0.5 * lsb + 1e-12) << v << " J" << j + 1;
        EXPECT_NEAR(uint_to_float(w.p, kPMin, kPMax, 16), 0.3, 25.0 / 65535);
        if (codec.band != MitBand::kV188) {
          CanFrame bad = f;
          bad.data[1] ^= 0x01;  // a low-nibble flip is caught
          ASSERT_TRUE(decode_mit(bad, codec.band, jj, w));
          EXPECT_FALSE(w.crc_ok);
          bad = f;
          bad.data[1] ^= 0x10;  // the XOR-nibble CRC cannot see high-nibble flips (protocol)
          ASSERT_TRUE(decode_mit(bad, codec.band, jj, w));
          EXPECT_TRUE(w.crc_ok);
        }
      }
    }
  }
  // torque beyond the frame saturates at the band limit instead of wrapping
  const auto v188 = make_mit_codec(fw("S-V1.8-8"), Variant::kPiper, false);
  int j = 0;
  MitWire w;
  ASSERT_TRUE(
      decode_mit(encode_mit(0, MitJointCommand{0, 0, 0, 0, 1e6}, v188), MitBand::kV188, j, w));
  EXPECT_EQ(w.t, 4095U);
  ASSERT_TRUE(
      decode_mit(encode_mit(0, MitJointCommand{0, 0, 0, 0, NAN}, v188), MitBand::kV188, j, w));
  EXPECT_NEAR(mit_wire_torque(w.t, MitBand::kV188), 0.0, 0.01);  // NaN → ~0, never full scale
}

TEST(PiperCommands, ControlFramesMatchTheReference) {
  EXPECT_EQ(encode_firmware_query().id, 0x4AFU);
  EXPECT_EQ(encode_firmware_query().data, (Bytes{0x01, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(encode_enable(true).id, 0x471U);
  EXPECT_EQ(encode_enable(true).data, (Bytes{0x07, 0x02, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(encode_enable(false, 3).data, (Bytes{0x03, 0x01, 0, 0, 0, 0, 0, 0}));
  const auto old = make_mit_codec(fw("S-V1.8-2"), Variant::kPiper, true);
  const auto neu = make_mit_codec(fw("S-V1.8-8"), Variant::kPiper, true);
  EXPECT_EQ(encode_mit_mode(old, 1).id, 0x151U);
  EXPECT_EQ(encode_mit_mode(old, 1).data, (Bytes{0x01, 0x04, 0x00, 0xAD, 0x00, 0x01, 0, 0}));
  EXPECT_EQ(encode_mit_mode(neu, 0).data, (Bytes{0x01, 0x06, 0x00, 0xAD, 0x00, 0x00, 0, 0}));
  EXPECT_EQ(encode_estop().id, 0x150U);
  EXPECT_EQ(encode_estop().data[0], 0x01);
  EXPECT_EQ(encode_resume().data[0], 0x02);
  EXPECT_EQ(encode_collision_level({1, 2, 3, 4, 5, 9}).data, (Bytes{1, 2, 3, 4, 5, 8, 0, 0}));
  EXPECT_EQ(encode_collision_level({}).id, 0x47AU);
  EXPECT_EQ(encode_collision_query().id, 0x477U);
  EXPECT_EQ(encode_collision_query().data[0], 0x02);
}

TEST(PiperFeedback, DecodesHandBuiltFeedbackFrames) {
  FeedbackImage img;
  int idx = -1;
  // 0x2A5: J1 = 90.000°, J2 = −45.500° (int32 BE, 0.001°)
  CanFrame a = make_frame(0x2A5, {0x00, 0x01, 0x5F, 0x90, 0xFF, 0xFF, 0x4E, 0x44});
  a.stamp_ns = 7;
  ASSERT_EQ(decode_feedback(a, img, idx), FrameKind::kJointAngles);
  EXPECT_EQ(idx, 0);
  EXPECT_NEAR(img.angle_rad[0], M_PI / 2, 1e-12);
  EXPECT_NEAR(img.angle_rad[1], -45.5 * M_PI / 180, 1e-12);
  EXPECT_EQ(img.angle_stamp_ns[0], 7);
  ASSERT_EQ(decode_feedback(make_frame(0x2A7, {0, 0, 0x03, 0xE8, 0, 0, 0, 0}), img, idx),
            FrameKind::kJointAngles);
  EXPECT_EQ(idx, 2);
  EXPECT_NEAR(img.angle_rad[4], 1e-3 * M_PI / 180 * 1000, 1e-12);
  // 0x253: speed −1.234 rad/s, current −2.5 A (signed), position 1.5 rad
  ASSERT_EQ(decode_feedback(make_frame(0x253, {0xFB, 0x2E, 0xF6, 0x3C, 0x00, 0x00, 0x05, 0xDC}),
                            img, idx),
            FrameKind::kHighSpeed);
  EXPECT_EQ(idx, 2);
  EXPECT_NEAR(img.high[2].speed_rad_s, -1.234, 1e-12);
  EXPECT_NEAR(img.high[2].current_a, -2.5, 1e-12);
  EXPECT_NEAR(img.high[2].position_rad, 1.5, 1e-12);
  // 0x266: 24.0 V, driver 35 °C, motor −5 °C, status enabled|collision, bus current 1.2 A
  ASSERT_EQ(decode_feedback(make_frame(0x266, {0x00, 0xF0, 0x00, 0x23, 0xFB, 0x50, 0x04, 0xB0}),
                            img, idx),
            FrameKind::kLowSpeed);
  EXPECT_EQ(idx, 5);
  EXPECT_NEAR(img.low[5].bus_voltage_v, 24.0, 1e-12);
  EXPECT_EQ(img.low[5].driver_temperature_c, 35.0);
  EXPECT_EQ(img.low[5].motor_temperature_c, -5.0);
  EXPECT_EQ(img.low[5].status, low_speed_bits::kEnabled | low_speed_bits::kCollision);
  EXPECT_NEAR(img.low[5].bus_current_a, 1.2, 1e-12);
  // 0x2A1: CAN control, e-stop, MIT (0x06), limit bits J2, comm bits J6
  ASSERT_EQ(decode_feedback(make_frame(0x2A1, {0x01, 0x01, 0x06, 0, 1, 0, 0x02, 0x20}), img, idx),
            FrameKind::kArmStatus);
  EXPECT_EQ(img.status.arm_status, 1);
  EXPECT_EQ(img.status.mode_feedback, 0x06);
  EXPECT_EQ(img.status.limit_bits, 0x02);
  EXPECT_EQ(img.status.comm_bits, 0x20);
  ASSERT_EQ(decode_feedback(make_frame(0x47B, {1, 2, 3, 4, 5, 6, 0, 0}), img, idx),
            FrameKind::kCollision);
  EXPECT_EQ(img.collision_level[5], 6);
}

TEST(PiperFeedback, MalformedAndUnknownFramesLeaveTheImageUntouched) {
  FeedbackImage img;
  int idx = 0;
  CanFrame shortf = make_frame(0x251, {1, 2, 3, 4, 5, 6, 7, 8});
  shortf.dlc = 6;
  EXPECT_EQ(decode_feedback(shortf, img, idx), FrameKind::kMalformed);
  CanFrame rtr = make_frame(0x2A5, {});
  rtr.flags = can_flags::kRtr;
  EXPECT_EQ(decode_feedback(rtr, img, idx), FrameKind::kMalformed);
  EXPECT_EQ(decode_feedback(make_frame(0x2A8, {}), img, idx), FrameKind::kUnknown);
  EXPECT_EQ(decode_feedback(make_frame(0x257, {}), img, idx), FrameKind::kUnknown);
  CanFrame ext = make_frame(0x251, {});
  ext.flags = can_flags::kExtended;
  EXPECT_EQ(decode_feedback(ext, img, idx), FrameKind::kUnknown);
  EXPECT_EQ(img.high_stamp_ns[0], -1);
  EXPECT_EQ(img.angle_stamp_ns[0], -1);
}

TEST(PiperFeedback, EncodersInvertTheDecoders) {
  FeedbackImage img;
  int idx = 0;
  HighSpeedFrame h{-3.21, 1.234, -0.777};
  ASSERT_EQ(decode_feedback(encode_high_speed(4, h), img, idx), FrameKind::kHighSpeed);
  EXPECT_NEAR(img.high[4].speed_rad_s, h.speed_rad_s, 5e-4);
  EXPECT_NEAR(img.high[4].current_a, h.current_a, 5e-4);
  EXPECT_NEAR(img.high[4].position_rad, h.position_rad, 5e-4);
  ASSERT_EQ(decode_feedback(encode_joint_angles(1, 0.1234, -2.5), img, idx),
            FrameKind::kJointAngles);
  EXPECT_NEAR(img.angle_rad[2], 0.1234, 1e-5);
  EXPECT_NEAR(img.angle_rad[3], -2.5, 1e-5);
  // out-of-range values saturate instead of wrapping sign
  ASSERT_EQ(decode_feedback(encode_high_speed(0, HighSpeedFrame{99.0, -99.0, 0}), img, idx),
            FrameKind::kHighSpeed);
  EXPECT_NEAR(img.high[0].speed_rad_s, 32.767, 1e-9);
  EXPECT_NEAR(img.high[0].current_a, -32.768, 1e-9);
}

TEST(PiperFeedback, FirmwareTextAccumulatesAcrossFrames) {
  FeedbackImage img;
  int idx = 0;
  const std::string text = "PIPER-HW S-V1.8-10 ";
  for (std::size_t at = 0; at < text.size(); at += 8) {
    Bytes b{};
    for (std::size_t k = 0; k < 8 && at + k < text.size(); ++k)
      b[k] = static_cast<uint8_t>(text[at + k]);
    ASSERT_EQ(decode_feedback(make_frame(0x4AF, b), img, idx), FrameKind::kFirmware);
  }
  const auto v =
      parse_firmware_version(std::string_view(img.firmware_text.data(), img.firmware_len));
  ASSERT_TRUE(v.has_value());
  EXPECT_EQ(*v, (FirmwareVersion{1, 8, 10}));
  for (int i = 0; i < 40; ++i) (void)decode_feedback(make_frame(0x4AF, {'z'}), img, idx);
  EXPECT_LE(img.firmware_len, img.firmware_text.size());
}

}  // namespace
}  // namespace openmaster::devices::piper
