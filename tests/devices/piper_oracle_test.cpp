// The PiPER emulator is an independent oracle for the driver's MIT encoding: it decodes with its
// own tables (hardware-protocols.md §1.4, emulator_piper.cpp), so a wrong sign or scale in the
// driver's tables (piper::make_mit_codec, used by PiperArm::configure) reaches the emulated
// joints as a wrong physical torque instead of cancelling out. These tests take the driver's own
// codec for each firmware band, change one entry of it, send a commanded torque through the
// driver's encoder (piper::encode_mit) and check that the emulator then disagrees.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <string>

#include "core/clock.hpp"
#include "devices/can_virtual.hpp"
#include "devices/emulator_piper.hpp"
#include "devices/piper_protocol.hpp"

namespace openmaster::devices {
namespace {

constexpr int64_t kMs = 1'000'000;

struct Band {
  const char* firmware;
  piper::Variant variant;
};
// One firmware per band of §1.4, plus the two sign-quirk cases (old firmware, PiPER-X S-V1.8-8).
constexpr std::array<Band, 5> kBands{{{"S-V1.6-3", piper::Variant::kPiper},
                                      {"S-V1.8-2", piper::Variant::kPiper},
                                      {"S-V1.8-5", piper::Variant::kPiper},
                                      {"S-V1.8-8", piper::Variant::kPiper},
                                      {"S-V1.8-8", piper::Variant::kPiperX}}};

// Commanded physical torques: within every band's limit on every joint, none zero.
constexpr ArmVector kTau{2.0, -3.0, 1.5, 0.8, -0.5, 0.3};

// The driver's codec for a firmware string (what PiperArm::configure builds).
piper::MitCodec driver_codec(const Band& b) {
  return piper::make_mit_codec(*piper::parse_firmware_version(b.firmware), b.variant, true);
}

// Largest decode error a correct codec allows: half a torque code step, physical N·m.
double half_step_nm(const piper::MitCodec& c, std::size_t j) {
  return 0.5 * 2.0 * c.wire_torque_limit() / (std::ldexp(1.0, c.torque_bits()) - 1.0) *
         c.torque_divisor[j];
}

// An emulated arm in MIT mode, driven frame by frame through the driver's encoder.
struct Bench {
  explicit Bench(const Band& b)
      : clock(1'000 * kMs),
        bus(clock, "can0"),
        host(bus.open("host")),
        emu(config(b), bus, clock.now_ns()) {}
  static PiperEmulatorConfig config(const Band& b) {
    PiperEmulatorConfig c;
    c.firmware = b.firmware;
    c.variant = b.variant;
    return c;
  }
  // Enables the drives and enters MIT mode with the mode byte of `codec` (the driver's).
  void enter_mit(const piper::MitCodec& codec) {
    ASSERT_TRUE(host->send(piper::encode_enable(true)));
    ASSERT_TRUE(host->send(piper::encode_mit_mode(codec, 0)));
    ASSERT_TRUE(emu.mit_active());
  }
  // Sends τ_ff on every joint, encoded with `codec`; returns what the emulated joints decoded.
  ArmVector send(const piper::MitCodec& codec, const ArmVector& tau) {
    for (int j = 0; j < kArmJoints; ++j) {
      piper::MitJointCommand c;
      c.tau_ff_nm = tau[static_cast<std::size_t>(j)];
      EXPECT_TRUE(host->send(piper::encode_mit(j, c, codec)));
    }
    return emu.commanded_tau_ff_nm();
  }
  void run_ms(int ms) {
    for (int i = 0; i < ms; ++i) {
      clock.advance_ns(kMs);
      emu.step(clock.now_ns());
    }
  }
  core::SimClock clock;
  VirtualCanBus bus;
  std::unique_ptr<VirtualCanEndpoint> host;
  PiperEmulator emu;
};

TEST(PiperEmulatorOracle, DecodesHandBuiltFramesFromTheReferenceTables) {
  // Frames packed by hand from the §1.4 layout (no driver code): p = v = kd = mid-code, kp = 0,
  // t = the code for +wire_t, decoded as code·span/(2^bits − 1) + min.
  struct Case {
    const char* firmware;
    int joint;
    bool wide;
    double physical_per_wire;  // §1.4 band table: b·c on J1–3, c on J4–6
    double sign;               // §1.4 sign quirks
  };
  const std::array<Case, 6> cases{{{"S-V1.6-3", 0, false, 4.0, -1.0},
                                   {"S-V1.6-3", 2, false, 4.0, 1.0},
                                   {"S-V1.8-2", 4, false, 0.813252, 1.0},
                                   {"S-V1.8-5", 1, false, 1.0, 1.0},
                                   {"S-V1.8-8", 3, true, 0.813252, 1.0},
                                   {"S-V1.8-10", 0, true, 1.0, 1.0}}};
  for (const Case& c : cases) {
    SCOPED_TRACE(std::string(c.firmware) + " J" + std::to_string(c.joint + 1));
    Bench bench({c.firmware, piper::Variant::kPiper});
    ASSERT_TRUE(bench.host->send(piper::encode_enable(true)));
    ASSERT_TRUE(bench.host->send(make_frame(
        0x151, {0x01, static_cast<uint8_t>(c.wide ? 0x06 : 0x04), 0x00, 0xAD, 0, 0, 0, 0})));
    ASSERT_TRUE(bench.emu.mit_active());
    const int bits = c.wide ? 12 : 8;
    const double lim = c.wide ? 16.0 : 8.0;
    const uint32_t t = c.wide ? 2900U : 180U;  // above mid-scale: positive wire torque
    const double wire_t = t * (2.0 * lim) / (std::ldexp(1.0, bits) - 1.0) - lim;
    std::array<uint8_t, 8> d{0x80, 0x00, 0x80, 0x00, 0x00, 0x80, 0x00, 0x00};
    if (c.wide) {
      d[6] = static_cast<uint8_t>(0x00 | (t >> 8));
      d[7] = static_cast<uint8_t>(t & 0xFF);
    } else {
      d[6] = static_cast<uint8_t>(0x00 | (t >> 4));
      uint8_t x = 0;
      for (std::size_t i = 0; i < 7; ++i) x ^= d[i];
      d[7] = static_cast<uint8_t>(((t & 0x0F) << 4) | (x & 0x0F));
    }
    ASSERT_TRUE(bench.host->send(make_frame(0x15A + static_cast<uint32_t>(c.joint), d)));
    EXPECT_EQ(bench.emu.counters().mit_frames, 1U);
    EXPECT_NEAR(bench.emu.commanded_tau_ff_nm()[static_cast<std::size_t>(c.joint)],
                c.sign * wire_t * c.physical_per_wire, 1e-12);
    EXPECT_NEAR(bench.emu.torque_limit_nm(c.joint), lim * c.physical_per_wire, 1e-12);
  }
}

TEST(PiperEmulatorOracle, TheDriversUnchangedTablesAgreeWithTheEmulator) {
  for (const Band& b : kBands) {
    SCOPED_TRACE(std::string(b.firmware) + (b.variant == piper::Variant::kPiperX ? " X" : ""));
    const piper::MitCodec codec = driver_codec(b);
    Bench bench(b);
    bench.enter_mit(codec);
    const ArmVector got = bench.send(codec, kTau);
    for (std::size_t j = 0; j < kArmJoints; ++j) {
      EXPECT_NEAR(got[j], kTau[j], half_step_nm(codec, j)) << "J" << j + 1;
    }
  }
}

TEST(PiperEmulatorOracle, FlippingOneSignInTheDriversFirmwareTableReversesThatJointsTorque) {
  for (const Band& b : kBands) {
    for (std::size_t flipped = 0; flipped < kArmJoints; ++flipped) {
      SCOPED_TRACE(std::string(b.firmware) + (b.variant == piper::Variant::kPiperX ? " X" : "") +
                   ", driver's flip[J" + std::to_string(flipped + 1) + "] inverted");
      const piper::MitCodec good = driver_codec(b);
      piper::MitCodec bad = good;
      bad.flip[flipped] = !bad.flip[flipped];
      Bench bench(b);
      bench.enter_mit(bad);
      const ArmVector got = bench.send(bad, kTau);
      for (std::size_t j = 0; j < kArmJoints; ++j) {
        if (j == flipped) {
          // The joint produces the opposite torque: the "delivers the commanded physical
          // torque" check (|got − τ| ≤ half a step) fails by 2|τ|.
          EXPECT_LT(got[j] * kTau[j], 0.0);
          EXPECT_NEAR(got[j], -kTau[j], half_step_nm(good, j));
          EXPECT_GT(std::abs(got[j] - kTau[j]), 10.0 * half_step_nm(good, j));
        } else {
          EXPECT_NEAR(got[j], kTau[j], half_step_nm(good, j)) << "J" << j + 1;
        }
      }
      // …and the emulated joint accelerates the wrong way (the plant-direction check).
      bench.run_ms(50);
      EXPECT_LT(bench.emu.qd()[flipped] * kTau[flipped], 0.0);
    }
  }
}

TEST(PiperEmulatorOracle, AWrongTorqueDivisorInTheDriversTableScalesThePhysicalTorque) {
  for (const Band& b : kBands) {
    const piper::MitCodec good = driver_codec(b);
    for (std::size_t j : {std::size_t{0}, std::size_t{4}}) {
      SCOPED_TRACE(std::string(b.firmware) + " J" + std::to_string(j + 1));
      // J1–3: the ×4 of the default band applied where it does not belong, or missing;
      // J4–6: the 0.813252 coefficient left out.
      piper::MitCodec bad = good;
      bad.torque_divisor[j] = j < 3 ? (good.torque_divisor[j] == 4.0 ? 1.0 : 4.0) : 1.0;
      Bench bench(b);
      bench.enter_mit(bad);
      const ArmVector got = bench.send(bad, kTau);
      // The emulated joint applies the wire torque × its own (correct) scale: τ·good/bad.
      const double want_ratio = good.torque_divisor[j] / bad.torque_divisor[j];
      EXPECT_NEAR(got[j], kTau[j] * want_ratio, half_step_nm(good, j));
      EXPECT_GT(std::abs(got[j] - kTau[j]), half_step_nm(good, j));
    }
  }
}

}  // namespace
}  // namespace openmaster::devices
