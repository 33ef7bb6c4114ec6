#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "core/clock.hpp"
#include "core/units.hpp"
#include "devices/can_virtual.hpp"
#include "devices/emulator_mf4005.hpp"
#include "devices/mf4005_motor.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::devices {
namespace {

using Bytes = std::array<uint8_t, 8>;
constexpr int64_t kMs = 1'000'000;
constexpr double kLsb = 33.0 / 4096.0;

TEST(Mf4005Protocol, CommandFramesMatchHandBuiltBytes) {
  const CanFrame on = mf4005::encode_simple(mf4005::kCmdMotorOn, 2);
  EXPECT_EQ(on.id, 0x142U);
  EXPECT_EQ(on.data, (Bytes{0x88, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(mf4005::encode_simple(mf4005::kCmdMotorOff, 4).id, 0x144U);
  // 1.0 A / (33/4096) = 124.1 → 124 = 0x007C, little-endian in D4–D5
  EXPECT_EQ(mf4005::encode_torque(2, 1.0).data, (Bytes{0xA1, 0, 0, 0, 0x7C, 0x00, 0, 0}));
  // −1.5 A → −186 = 0xFF46
  EXPECT_EQ(mf4005::encode_torque(2, -1.5).data, (Bytes{0xA1, 0, 0, 0, 0x46, 0xFF, 0, 0}));
  // beyond ±16.5 A: clamped to ±2048
  EXPECT_EQ(mf4005::encode_torque(2, 100.0).data, (Bytes{0xA1, 0, 0, 0, 0x00, 0x08, 0, 0}));
  EXPECT_EQ(mf4005::encode_torque(2, -100.0).data, (Bytes{0xA1, 0, 0, 0, 0x00, 0xF8, 0, 0}));
  EXPECT_EQ(mf4005::iq_to_lsb(NAN), 0);
}

TEST(Mf4005Protocol, CommonReplyOnBothReplyIds) {
  // temp 40 °C, iq −100 LSB, speed −360 dps, encoder 0x1234
  const Bytes d{0xA1, 0x28, 0x9C, 0xFF, 0x98, 0xFE, 0x34, 0x12};
  for (uint32_t base : {0x140U, 0x180U}) {
    mf4005::Reply r;
    ASSERT_TRUE(
        mf4005::decode_reply(make_frame(base + 2, d), 2, base, mf4005::StatusLayout::kV236, r));
    EXPECT_TRUE(r.has_common);
    EXPECT_EQ(r.command, 0xA1);
    EXPECT_EQ(r.temperature_c, 40.0);
    EXPECT_NEAR(r.iq_a, -100 * kLsb, 1e-12);
    EXPECT_NEAR(r.iq_a, -0.8057, 1e-4);
    EXPECT_EQ(r.speed_dps, -360.0);
    EXPECT_EQ(r.encoder, 0x1234);
  }
  mf4005::Reply r;
  // a 0x182 reply is not motor 2's when it uses 0x140 + id, nor motor 4's
  EXPECT_FALSE(
      mf4005::decode_reply(make_frame(0x182, d), 2, 0x140, mf4005::StatusLayout::kV236, r));
  EXPECT_FALSE(
      mf4005::decode_reply(make_frame(0x182, d), 4, 0x180, mf4005::StatusLayout::kV236, r));
  CanFrame shortf = make_frame(0x142, d);
  shortf.dlc = 7;
  EXPECT_FALSE(mf4005::decode_reply(shortf, 2, 0x140, mf4005::StatusLayout::kV236, r));
  EXPECT_FALSE(mf4005::decode_reply(make_frame(0x142, {0x55}), 2, 0x140,
                                    mf4005::StatusLayout::kV236, r));  // unknown command byte
  // negative temperature (int8)
  ASSERT_TRUE(mf4005::decode_reply(make_frame(0x142, {0x9C, 0xF6}), 2, 0x140,
                                   mf4005::StatusLayout::kV236, r));
  EXPECT_EQ(r.temperature_c, -10.0);
}

TEST(Mf4005Protocol, StatusRepliesInBothLayouts) {
  mf4005::Reply r;
  // V2.36: 30 °C, 12.40 V (int16 0.01 V), 1.50 A, motor off (0x10), errors UV|motor over-temp
  ASSERT_TRUE(
      mf4005::decode_reply(make_frame(0x142, {0x9A, 0x1E, 0xD8, 0x04, 0x96, 0x00, 0x10, 0x09}), 2,
                           0x140, mf4005::StatusLayout::kV236, r));
  EXPECT_TRUE(r.has_status);
  EXPECT_NEAR(r.bus_voltage_v, 12.40, 1e-9);
  EXPECT_NEAR(r.bus_current_a, 1.50, 1e-9);
  EXPECT_TRUE(r.motor_off);
  EXPECT_EQ(r.error_bits, mf4005::error_bits::kUnderVoltage | mf4005::error_bits::kMotorOverTemp);
  // V2.35: uint16 0.1 V → 124 = 12.4 V
  ASSERT_TRUE(mf4005::decode_reply(make_frame(0x142, {0x9B, 0x1E, 0x7C, 0x00, 0, 0, 0, 0x00}), 2,
                                   0x140, mf4005::StatusLayout::kV235, r));
  EXPECT_NEAR(r.bus_voltage_v, 12.4, 1e-9);
  EXPECT_EQ(r.error_bits, 0);
}

TEST(Mf4005Protocol, MultiTurnIsSigned56Bit) {
  mf4005::Reply r;
  ASSERT_TRUE(
      mf4005::decode_reply(make_frame(0x142, {0x92, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}), 2,
                           0x140, mf4005::StatusLayout::kV236, r));
  EXPECT_EQ(r.multi_turn_centideg, -1);
  ASSERT_TRUE(mf4005::decode_reply(make_frame(0x142, {0x92, 0x80, 0xEE, 0x36, 0, 0, 0, 0}), 2,
                                   0x140, mf4005::StatusLayout::kV236, r));
  EXPECT_EQ(r.multi_turn_centideg, 3600000);  // 36000.00° = 100 turns
  for (int64_t v : {int64_t{0}, int64_t{-123456789}, (int64_t{1} << 54), -(int64_t{1} << 55)}) {
    ASSERT_TRUE(mf4005::decode_reply(mf4005::encode_multi_turn_reply(0x142, v), 2, 0x140,
                                     mf4005::StatusLayout::kV236, r));
    EXPECT_EQ(r.multi_turn_centideg, v);
  }
}

// Two axes of one hand on one bus: IDs 2 (replies 0x142) and 4 (replies 0x184, V2.36 unit).
struct Hand {
  Hand()
      : clock(5'000 * kMs),
        bus(clock, "can1"),
        h2(bus.open("host-2")),
        h4(bus.open("host-4")),
        e2(emu(2, 0x140), bus, clock.now_ns()),
        e4(emu(4, 0x180), bus, clock.now_ns()),
        m2(cfg(2, 0x140, 1.0), *h2, clock),
        m4(cfg(4, 0x180, -1.0), *h4, clock) {}
  static Mf4005EmulatorConfig emu(int id, int base) {
    Mf4005EmulatorConfig c;
    c.motor_id = id;
    c.reply_id_base = base;
    return c;
  }
  static Mf4005Config cfg(int id, int base, double sign) {
    Mf4005Config c;
    c.name = "axis" + std::to_string(id);
    c.motor_id = id;
    c.reply_id_base = base;
    c.sign = sign;
    return c;
  }
  void start() {
    for (Mf4005Motor* m : {&m2, &m4}) {
      m->configure();
      m->activate();
    }
  }
  void advance(int64_t ms) {
    for (int64_t i = 0; i < ms; ++i) {
      clock.advance_ns(kMs);
      e2.step(clock.now_ns());
      e4.step(clock.now_ns());
    }
  }
  core::SimClock clock;
  VirtualCanBus bus;
  std::unique_ptr<VirtualCanEndpoint> h2, h4;
  Mf4005Emulator e2, e4;
  Mf4005Motor m2, m4;
};

TEST(Mf4005Motor, RoundTripScalingSignAndNoCrosstalk) {
  Hand hand;
  hand.start();
  ASSERT_TRUE(hand.e2.motor_on());
  ASSERT_TRUE(hand.e4.motor_on());
  WristFeedback f2, f4;
  ASSERT_TRUE(hand.m2.write_current(1.0));
  ASSERT_TRUE(hand.m4.write_current(0.5));
  ASSERT_TRUE(hand.m2.read(f2));
  ASSERT_TRUE(hand.m4.read(f4));
  EXPECT_NEAR(hand.e2.commanded_current_a(), 1.0, kLsb / 2);
  EXPECT_NEAR(hand.e4.commanded_current_a(), -0.5, kLsb / 2);  // sign −1 on axis 4
  // the drive reports 0.631 × commanded; sign applied back on axis 4
  EXPECT_NEAR(f2.current_a, 0.631 * 1.0, kLsb);
  EXPECT_NEAR(f4.current_a, 0.631 * 0.5, kLsb);
  EXPECT_NEAR(f2.temperature_c, 25.0, 1.0);
  EXPECT_EQ(hand.m2.counters().malformed, 0U);
  EXPECT_EQ(hand.m4.counters().malformed, 0U);
  // the rotor turns in the commanded direction (interface sign)
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(hand.m2.write_current(0.3));
    ASSERT_TRUE(hand.m4.write_current(0.3));
    hand.advance(5);
    (void)hand.m2.read(f2);
    (void)hand.m4.read(f4);
  }
  EXPECT_GT(f2.velocity_rad_s, 0.5);
  EXPECT_GT(f4.velocity_rad_s, 0.5);
  EXPECT_LT(hand.e4.angle_rad(), 0.25);  // the drive itself turned negative
}

TEST(Mf4005Motor, MultiTurnAngleFollowsTheRotorOverManyTurns) {
  Hand hand;
  hand.start();
  WristFeedback f;
  double max_err = 0.0;
  for (int i = 0; i < 400; ++i) {  // 2 s at 200 Hz, several turns
    hand.advance(5);
    ASSERT_TRUE(hand.m2.write_current(i < 300 ? 0.4 : -0.4));
    ASSERT_TRUE(hand.m2.read(f));
    max_err = std::max(max_err, std::abs(f.angle_rad - hand.e2.angle_rad()));
  }
  EXPECT_GT(std::abs(hand.e2.angle_rad()), 4.0 * core::kTwoPi);
  EXPECT_LT(max_err, 3.0 * core::kTwoPi / 65536.0 + 1e-4);  // encoder counts + 0.01° of 0x92
}

TEST(Mf4005Motor, HostClampLimitsTheCurrent) {
  Hand hand;
  hand.start();
  ASSERT_TRUE(hand.m2.write_current(5.0));
  EXPECT_NEAR(hand.e2.commanded_current_a(), 1.5, kLsb / 2);
  ASSERT_TRUE(hand.m2.write_current(-50.0));
  EXPECT_NEAR(hand.e2.commanded_current_a(), -1.5, kLsb / 2);
  EXPECT_EQ(hand.m2.counters().clamped, 2U);
}

TEST(Mf4005Motor, DriveErrorBitsAreReportedAndTheMotorSwitchedOff) {
  Hand hand;
  hand.start();
  WristFeedback f;
  hand.e2.inject_error(mf4005::error_bits::kOverCurrent);
  int cycles = 0;
  while (hand.m2.state() == DeviceState::kActive && cycles < 40) {
    (void)hand.m2.write_current(1.0);
    (void)hand.m2.read(f);
    hand.advance(5);
    ++cycles;
  }
  EXPECT_LE(cycles, 20);  // within one status period (20 writes)
  EXPECT_EQ(hand.m2.state(), DeviceState::kFault);
  EXPECT_EQ(hand.m2.fault().code, mf4005_fault::kDriveErrorBase | mf4005::error_bits::kOverCurrent);
  EXPECT_EQ(f.error_bits, mf4005::error_bits::kOverCurrent);
  EXPECT_GE(hand.e2.counters().motor_off, 1U);
  EXPECT_FALSE(hand.e2.motor_on());
  EXPECT_FALSE(hand.m2.write_current(1.0));
  EXPECT_EQ(hand.m4.state(), DeviceState::kActive);  // the other axis is unaffected
  EXPECT_FALSE(hand.m2.clear_fault());               // cause still present
  hand.e2.remove_error_cause();
  EXPECT_TRUE(hand.m2.clear_fault());
  EXPECT_EQ(hand.m2.state(), DeviceState::kInactive);
  hand.m2.activate();
  EXPECT_TRUE(hand.e2.motor_on());
}

TEST(Mf4005Motor, SilentDriveTripsTheWatchdog) {
  Hand hand;
  hand.start();
  WristFeedback f;
  hand.e4.set_silent(true);
  for (int i = 0; i < 6; ++i) {
    (void)hand.m4.write_current(0.2);
    (void)hand.m4.read(f);
    hand.advance(5);
  }
  EXPECT_EQ(hand.m4.state(), DeviceState::kFault);
  EXPECT_EQ(hand.m4.fault().code, mf4005_fault::kNoReply);
}

// A stall of the host (which paused its requests too) is ridden through: the watchdog counts the
// host's running time; a drive that still does not answer after it trips within 20 ms of it.
TEST(Mf4005Motor, AHostStallIsRiddenThroughButADriveStillSilentAfterItTrips) {
  Hand hand;
  hand.start();
  WristFeedback f;
  const auto cycle = [&] {
    (void)hand.m4.write_current(0.2);
    hand.advance(5);
    (void)hand.m4.read(f);
  };
  for (int i = 0; i < 6; ++i) cycle();
  ASSERT_EQ(hand.m4.state(), DeviceState::kActive);
  hand.clock.advance_ns(40 * kMs);  // host and drive both paused, 40 ms > the 20 ms watchdog
  for (int i = 0; i < 3; ++i) {     // catch-up reads
    (void)hand.m4.read(f);
    EXPECT_EQ(hand.m4.state(), DeviceState::kActive) << hand.m4.fault().what;
  }
  for (int i = 0; i < 20; ++i) cycle();
  EXPECT_EQ(hand.m4.state(), DeviceState::kActive);

  hand.clock.advance_ns(40 * kMs);
  hand.e4.set_silent(true);
  int ms = 0;
  while (hand.m4.state() == DeviceState::kActive && ms < 100) {
    (void)hand.m4.read(f);
    (void)hand.m4.write_current(0.2);
    hand.advance(5);
    ms += 5;
  }
  EXPECT_EQ(hand.m4.state(), DeviceState::kFault);
  EXPECT_EQ(hand.m4.fault().code, mf4005_fault::kNoReply);
  EXPECT_LE(ms, 20);
}

TEST(Mf4005Motor, WrongReplyIdIsASetupErrorNamingIt) {
  core::SimClock clock;
  VirtualCanBus bus(clock, "can1");
  auto host = bus.open("host");
  Mf4005Emulator e(Hand::emu(2, 0x140), bus);
  Mf4005Config c = Hand::cfg(2, 0x180, 1.0);  // unit actually answers on 0x142
  c.reply_timeout_ms = 10;
  Mf4005Motor m(c, *host, clock);
  try {
    m.configure();
    FAIL();
  } catch (const std::runtime_error& err) {
    // The drive's own reply tells its generation: the refusal names what was read and the fix.
    const std::string what = err.what();
    EXPECT_NE(what.find("replies on 0x142"), std::string::npos) << what;
    EXPECT_NE(what.find("status layout v235"), std::string::npos) << what;
    EXPECT_NE(what.find("set reply_id_base: 320"), std::string::npos) << what;
  }
  EXPECT_EQ(m.state(), DeviceState::kUnconfigured);
  c.reply_id_base = 0x150;
  Mf4005Motor bad(c, *host, clock);
  EXPECT_THROW(bad.configure(), std::invalid_argument);
}

TEST(Mf4005Motor, TheStatusLayoutFollowsTheReplyIdGeneration) {
  // auto: the V2.35 unit (0x140 + ID) reports its bus voltage in the V2.35 layout (uint16
  // 0.1 V), the V2.36 unit (0x180 + ID) in LK236's (int16 0.01 V); both read back 12.4 V.
  Hand hand;
  hand.start();
  hand.advance(5);
  EXPECT_NEAR(hand.m2.bus_voltage_v(), 12.4, 0.05 + 1e-9);
  EXPECT_NEAR(hand.m4.bus_voltage_v(), 12.4, 0.005 + 1e-9);
  // An explicit layout of the other generation is refused before anything is sent.
  core::SimClock clock;
  VirtualCanBus bus(clock, "can1");
  auto host = bus.open("host");
  Mf4005Config c = Hand::cfg(2, 0x140, 1.0);
  c.status_layout = mf4005::StatusLayout::kV236;
  Mf4005Motor m(c, *host, clock);
  try {
    m.configure();
    FAIL();
  } catch (const std::invalid_argument& err) {
    const std::string what = err.what();
    EXPECT_NE(what.find("status_layout v236 is not the layout of reply_id_base 0x140"),
              std::string::npos)
        << what;
  }
  EXPECT_EQ(host->stats().tx_frames, 0U);
}

TEST(Mf4005Motor, MalformedRepliesAreCountedAndDropped) {
  Hand hand;
  hand.start();
  WristFeedback f;
  ASSERT_TRUE(hand.m2.write_current(0.2));
  ASSERT_TRUE(hand.m2.read(f));
  auto rogue = hand.bus.open("rogue");
  CanFrame shortf = mf4005::encode_common_reply(0x142, 0xA1, 99, 9.0, 999, 0);
  shortf.dlc = 4;
  ASSERT_TRUE(rogue->send(shortf));
  ASSERT_TRUE(rogue->send(make_frame(0x142, {0x42})));
  WristFeedback g;
  ASSERT_TRUE(hand.m2.read(g));
  EXPECT_EQ(hand.m2.counters().malformed, 2U);
  EXPECT_EQ(g.temperature_c, f.temperature_c);
  EXPECT_EQ(g.current_a, f.current_a);
}

TEST(Mf4005Motor, WriteAndReadAllocateNothing) {
  Hand hand;
  hand.start();
  WristFeedback f;
  openmaster::test::AllocGuard guard;
  for (int i = 0; i < 100; ++i) {
    (void)hand.m2.write_current(0.1);
    (void)hand.m2.read(f);
  }
  EXPECT_EQ(guard.allocations(), 0);
}

}  // namespace
}  // namespace openmaster::devices
