// PiPER driver against the PiPER emulator on the virtual bus, on simulated time.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>

#include "core/clock.hpp"
#include "devices/can_virtual.hpp"
#include "devices/emulator_piper.hpp"
#include "devices/piper_arm.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::devices {
namespace {

constexpr int64_t kMs = 1'000'000;

struct Rig {
  explicit Rig(const std::string& firmware, PiperConfig arm_config = {},
               piper::Variant variant = piper::Variant::kPiper)
      : clock(1'000 * kMs),
        bus(clock, "can0"),
        host(bus.open("host")),
        emu(make_emu_config(firmware, variant), bus, clock.now_ns()),
        arm(with_fast_timeouts(arm_config), *host, clock) {}

  static PiperEmulatorConfig make_emu_config(const std::string& fw, piper::Variant variant) {
    PiperEmulatorConfig c;
    c.firmware = fw;
    c.variant = variant;
    return c;
  }
  static PiperConfig with_fast_timeouts(PiperConfig c) {
    c.firmware_timeout_ms = 50;
    c.enable_timeout_ms = 50;
    return c;
  }
  // Advances simulated time in 1-ms ticks, stepping the emulator.
  void advance(int64_t ms) {
    for (int64_t i = 0; i < ms; ++i) {
      clock.advance_ns(kMs);
      emu.step(clock.now_ns());
    }
  }
  void start() {
    emu.step(clock.now_ns());
    arm.configure();
    arm.activate();
    advance(10);
  }
  // One 200-Hz cycle: read, write, 5 ms of plant.
  bool cycle(const MitCommand& cmd, ArmFeedback& fb) {
    const bool ok = arm.read(fb);
    const bool sent = arm.write(cmd);
    advance(5);
    return ok && sent;
  }

  core::SimClock clock;
  VirtualCanBus bus;
  std::unique_ptr<VirtualCanEndpoint> host;
  PiperEmulator emu;
  PiperArm arm;
};

MitCommand torque(const ArmVector& tau) {
  MitCommand c;
  c.tau_ff_nm = tau;
  return c;
}

TEST(PiperArm, EachFirmwareBandDeliversTheCommandedPhysicalTorque) {
  const ArmVector tau{2.0, -3.0, 1.5, 0.8, -0.5, 0.3};
  for (const char* fw : {"S-V1.6-3", "S-V1.8-2", "S-V1.8-5", "S-V1.8-8", "S-V1.8-10"}) {
    SCOPED_TRACE(fw);
    Rig rig(fw);
    rig.start();
    EXPECT_EQ(rig.arm.state(), DeviceState::kActive);
    EXPECT_EQ(rig.arm.firmware(), *piper::parse_firmware_version(fw));
    ASSERT_TRUE(rig.emu.mit_active());
    ArmFeedback fb;
    for (int i = 0; i < 20; ++i) rig.cycle(torque(tau), fb);
    ASSERT_TRUE(rig.arm.read(fb));
    const ArmVector got = rig.emu.commanded_tau_ff_nm();
    const ArmVector applied = rig.emu.applied_torque_nm();
    const auto& codec = rig.arm.codec();
    for (std::size_t j = 0; j < kArmJoints; ++j) {
      const double lsb = 2.0 * codec.wire_torque_limit() / ((1 << codec.torque_bits()) - 1) *
                         codec.torque_divisor[j];
      EXPECT_NEAR(got[j], tau[j], 0.5 * lsb + 1e-9) << "J" << j + 1;
      // the drive-estimated effort read back matches what the joint applied (current LSB)
      EXPECT_NEAR(fb.effort_nm[j], applied[j], 1e-3 * piper::kTorqueConstantNmPerA[j] + 1e-9);
      // the plant moves in the commanded direction: sign quirks handled
      EXPECT_GT(rig.emu.qd()[j] * tau[j], 0.0) << "J" << j + 1;
      EXPECT_GT(fb.qd_rad_s[j] * tau[j], 0.0) << "J" << j + 1;
    }
    EXPECT_TRUE(fb.status_bits & arm_status::kEnabled);
    EXPECT_EQ(rig.emu.counters().crc_errors, 0U);
    EXPECT_EQ(rig.emu.counters().mit_ignored, 0U);
  }
}

TEST(PiperArm, FeedbackMatchesThePlant) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  for (int i = 0; i < 40; ++i) rig.cycle(torque({0.5, 0.5, -0.3, 0.05, 0.05, -0.02}), fb);
  // read right after a feedback slot: angles are the plant's at that slot (0.001° resolution)
  rig.emu.step(rig.clock.now_ns());
  ASSERT_TRUE(rig.arm.read(fb));
  const ArmVector q = rig.emu.q();
  const ArmVector qd = rig.emu.qd();
  for (std::size_t j = 0; j < kArmJoints; ++j) {
    EXPECT_NEAR(fb.q_rad[j], q[j], 1e-5) << j;
    EXPECT_NEAR(fb.qd_rad_s[j], qd[j], 1e-3) << j;
    EXPECT_NEAR(fb.temperature_c[j], 32.0, 1e-9);
  }
  EXPECT_EQ(fb.stamp_ns, rig.clock.now_ns());
}

TEST(PiperArm, VelocityDesiredTracksMeasuredVelocityWithZeroKp) {
  // the leader's MIT use: kp = 0, v_des = measured q̇ → the kd term vanishes, τ ≈ τ_ff
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  MitCommand cmd = torque({1.0, 1.0, 1.0, 0.1, 0.1, 0.1});
  cmd.kd = {0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  for (int i = 0; i < 30; ++i) {
    if (rig.arm.read(fb)) cmd.v_des_rad_s = fb.qd_rad_s;
    (void)rig.arm.write(cmd);
    rig.advance(5);
  }
  EXPECT_GT(rig.emu.qd()[0], 0.1);
}

TEST(PiperArm, HostClampLimitsTorque) {
  PiperConfig c;
  c.torque_limit_nm = {5.0, 5.0, 5.0, 2.0, 2.0, 2.0};
  Rig rig("S-V1.8-8", c);
  rig.start();
  ArmFeedback fb;
  rig.cycle(torque({100, -100, 4.0, 50, -50, NAN}), fb);
  const ArmVector got = rig.emu.commanded_tau_ff_nm();
  EXPECT_NEAR(got[0], 5.0, 0.01);
  EXPECT_NEAR(got[1], -5.0, 0.01);
  EXPECT_NEAR(got[2], 4.0, 0.01);
  EXPECT_NEAR(got[3], 2.0, 0.01);
  EXPECT_NEAR(got[4], -2.0, 0.01);
  EXPECT_NEAR(got[5], 0.0, 0.01);             // NaN → zero torque
  EXPECT_EQ(rig.arm.counters().clamped, 4U);  // NaN is zeroed, not clamped
  // the frame's own range caps the configured limit (default band: J4–6 ≈ 6.5 N·m)
  PiperConfig big;
  big.torque_limit_nm = {50, 50, 50, 50, 50, 50};
  Rig old("S-V1.8-2", big);
  old.start();
  old.cycle(torque({40, 0, 0, 40, 0, 0}), fb);
  EXPECT_NEAR(old.emu.commanded_tau_ff_nm()[0], 32.0, 0.3);
  EXPECT_NEAR(old.emu.commanded_tau_ff_nm()[3], 6.506, 0.06);
}

TEST(PiperArm, SilentFeedbackTripsTheWatchdogAndZeroesTorque) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(rig.cycle(torque({3, 3, 3, 1, 1, 1}), fb));
  rig.emu.set_silent(true);
  int cycles = 0;
  while (rig.arm.state() == DeviceState::kActive && cycles < 20) {
    (void)rig.arm.read(fb);
    (void)rig.arm.write(torque({3, 3, 3, 1, 1, 1}));
    rig.advance(5);
    ++cycles;
  }
  EXPECT_EQ(rig.arm.state(), DeviceState::kFault);
  EXPECT_EQ(rig.arm.fault().code, piper_fault::kFeedbackTimeout);
  EXPECT_LE(cycles * 5, 25 + 10);  // within the 25 ms limit plus one cycle
  for (double t : rig.emu.commanded_tau_ff_nm()) EXPECT_NEAR(t, 0.0, 0.01);
  EXPECT_FALSE(rig.arm.write(torque({3, 3, 3, 1, 1, 1})));
  EXPECT_FALSE(rig.arm.clear_fault());  // still silent
  rig.emu.set_silent(false);
  rig.advance(30);
  EXPECT_TRUE(rig.arm.clear_fault());
  EXPECT_EQ(rig.arm.state(), DeviceState::kInactive);
  rig.arm.activate();
  EXPECT_EQ(rig.arm.state(), DeviceState::kActive);
}

// A machine stall pauses this process and the arm's stream as it sees it: after it every frame
// is older than its limit on the wall clock, though the host was not there to miss anything. The
// watchdog counts the host's running time (a read gap beyond host_gap_ms, 10 ms, is its absence),
// so the stall and the catch-up reads after it (a late loop runs its missed cycles back to back)
// ride through, and an arm still silent after it trips after 25 ms of running time.
TEST(PiperArm, AHostStallIsRiddenThroughButAnArmStillSilentAfterItTrips) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(rig.cycle(torque({3, 3, 3, 1, 1, 1}), fb));
  rig.clock.advance_ns(40 * kMs);  // host and emulator both paused, 40 ms > the 25 ms limit
  for (int i = 0; i < 3; ++i) {    // catch-up reads before the arm's stream resumes
    EXPECT_TRUE(rig.arm.read(fb));
    EXPECT_EQ(rig.arm.state(), DeviceState::kActive) << rig.arm.fault().what;
  }
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(rig.cycle(torque({3, 3, 3, 1, 1, 1}), fb)) << "cycle " << i;
  }
  EXPECT_EQ(rig.arm.state(), DeviceState::kActive);

  rig.clock.advance_ns(40 * kMs);
  rig.emu.set_silent(true);  // this time the arm does not come back
  int ms = 0;
  while (rig.arm.state() == DeviceState::kActive && ms < 100) {
    (void)rig.arm.read(fb);
    rig.advance(5);
    ms += 5;
  }
  EXPECT_EQ(rig.arm.state(), DeviceState::kFault);
  EXPECT_EQ(rig.arm.fault().code, piper_fault::kFeedbackTimeout);
  // 25 ms of running time since the last frame (of the stall's gap at most host_gap_ms counts):
  // the trip comes 20–25 ms after the stall, at the read after which the loop stops (+5 ms).
  EXPECT_GE(ms, 20);
  EXPECT_LE(ms, 30);
  for (double t : rig.emu.commanded_tau_ff_nm()) EXPECT_NEAR(t, 0.0, 0.01);
}

// A host that is always late still trips: each read counts at most host_gap_ms of its gap.
TEST(PiperArm, ALoopThatIsAlwaysLateStillTripsOnASilentArm) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(rig.cycle(torque({3, 3, 3, 1, 1, 1}), fb));
  rig.emu.set_silent(true);
  int ms = 0;
  while (rig.arm.state() == DeviceState::kActive && ms < 200) {
    (void)rig.arm.read(fb);
    rig.advance(15);  // 15 ms between reads: 10 ms of each gap count
    ms += 15;
  }
  EXPECT_EQ(rig.arm.state(), DeviceState::kFault);
  EXPECT_LE(ms, 60);
}

TEST(PiperArm, MalformedFramesAreCountedAndDropped) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  ASSERT_TRUE(rig.arm.read(fb));
  const double q0 = fb.q_rad[0];
  CanFrame bad = piper::encode_joint_angles(0, 2.0, 2.0);
  bad.dlc = 5;
  rig.emu.send_raw(bad);
  CanFrame rtr = piper::encode_high_speed(0, {9.0, 9.0, 9.0});
  rtr.flags = can_flags::kRtr;
  rig.emu.send_raw(rtr);
  rig.emu.send_raw(make_frame(0x2A8, {}));  // gripper feedback: not used
  ASSERT_TRUE(rig.arm.read(fb));
  EXPECT_EQ(rig.arm.counters().malformed, 2U);
  EXPECT_GE(rig.arm.counters().unknown, 1U);
  EXPECT_NEAR(fb.q_rad[0], q0, 1e-9);
  EXPECT_NE(fb.qd_rad_s[0], 9.0);
  EXPECT_EQ(rig.arm.state(), DeviceState::kActive);
}

TEST(PiperArm, EStopAndArmReportedErrors) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  rig.emu.set_low_speed_status(2, piper::low_speed_bits::kCollision);
  rig.advance(30);
  ASSERT_TRUE(rig.arm.read(fb));
  EXPECT_TRUE(fb.status_bits & arm_status::kCollision);
  EXPECT_TRUE(fb.status_bits & arm_status::kEnabled);
  rig.emu.set_arm_status(1);  // e-stop pressed on the arm
  rig.advance(6);
  (void)rig.arm.read(fb);
  EXPECT_EQ(rig.arm.state(), DeviceState::kFault);
  EXPECT_EQ(rig.arm.fault().code, piper_fault::kEStop);
  EXPECT_TRUE(fb.status_bits & arm_status::kEStop);

  Rig rig2("S-V1.8-8");
  rig2.start();
  rig2.arm.estop();
  EXPECT_TRUE(rig2.emu.estopped());
  EXPECT_EQ(rig2.arm.state(), DeviceState::kFault);
  EXPECT_FALSE(rig2.arm.write(MitCommand{}));
}

TEST(PiperArm, CollisionLevelIsSetAndConfirmedAtActivate) {
  PiperConfig c;
  c.set_collision_level = true;
  c.collision_level = {3, 3, 3, 1, 2, 0};
  Rig rig("S-V1.8-8", c);
  rig.start();
  EXPECT_EQ(rig.emu.collision_level(), (std::array<uint8_t, 6>{3, 3, 3, 1, 2, 0}));
  PiperConfig bad;
  bad.collision_level = {9, 0, 0, 0, 0, 0};
  Rig rig2("S-V1.8-8", bad);
  EXPECT_THROW(rig2.arm.configure(), std::invalid_argument);
}

TEST(PiperArm, WrongFirmwareOverrideIsVisibleAsIgnoredFrames) {
  // why the 0x4AF query matters: the old-frame encoding is ignored by S-V1.8-8
  PiperConfig c;
  c.firmware_override = "S-V1.8-2";
  Rig rig("S-V1.8-8", c);
  rig.start();
  ArmFeedback fb;
  rig.cycle(torque({1, 1, 1, 1, 1, 1}), fb);
  EXPECT_FALSE(rig.emu.mit_active());
  EXPECT_GT(rig.emu.counters().mit_ignored, 0U);
  EXPECT_EQ(rig.emu.counters().firmware_queries, 0U);
}

// A firmware query lost on the way (an adapter still settling after it opened the channel) is
// asked again while nothing of the reply has come; the reply then configures the arm.
TEST(PiperArm, AFirmwareQueryLostOnTheWayIsAskedAgain) {
  core::SimClock clock(1'000 * kMs);
  VirtualCanBus bus(clock, "can0");
  auto host = bus.open("host");
  PiperEmulator emu(Rig::make_emu_config("S-V1.8-8", piper::Variant::kPiper), bus, clock.now_ns());
  emu.lose_firmware_queries(2);
  PiperConfig c;
  c.firmware_timeout_ms = 2000;  // the simulated clock stands still: the wall clock ends the wait
  PiperArm arm(c, *host, clock);
  emu.step(clock.now_ns());
  arm.configure();
  EXPECT_EQ(arm.firmware().minor, 8);
  EXPECT_EQ(arm.firmware().build, 8);
  EXPECT_EQ(emu.counters().firmware_queries, 3U);  // two lost, the third answered
}

TEST(PiperArm, SetupErrorsThrowWithContext) {
  core::SimClock clock;
  VirtualCanBus bus(clock, "can7");
  auto host = bus.open("host");
  PiperConfig c;
  c.name = "left";
  c.firmware_timeout_ms = 20;
  c.enable_timeout_ms = 20;
  PiperArm arm(c, *host, clock);
  try {
    arm.configure();
    FAIL() << "configured without an arm on the bus";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("left"), std::string::npos) << what;
    EXPECT_NE(what.find("0x4AF"), std::string::npos) << what;
    EXPECT_NE(what.find("can7"), std::string::npos) << what;
  }
  c.firmware_override = "garbage";
  PiperArm arm2(c, *host, clock);
  EXPECT_THROW(arm2.configure(), std::invalid_argument);
  c.firmware_override = "S-V1.8-8";
  PiperArm arm3(c, *host, clock);
  arm3.configure();
  EXPECT_THROW(arm3.activate(), std::runtime_error);  // nobody reports "enabled"
}

TEST(PiperArm, ReadAndWriteAllocateNothing) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  const MitCommand cmd = torque({1, 1, 1, 0.2, 0.2, 0.2});
  rig.cycle(cmd, fb);
  rig.advance(5);
  openmaster::test::AllocGuard guard;
  for (int i = 0; i < 50; ++i) {
    (void)rig.arm.read(fb);
    (void)rig.arm.write(cmd);
  }
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(PiperArm, BusTrafficPerCycleMatchesTheBudget) {
  Rig rig("S-V1.8-8");
  rig.start();
  ArmFeedback fb;
  const uint64_t tx0 = rig.host->stats().tx_frames;
  const uint64_t on_bus0 = rig.bus.frames_on_bus();
  for (int i = 0; i < 200; ++i) rig.cycle(MitCommand{}, fb);  // 1 s of simulated time
  EXPECT_EQ(rig.host->stats().tx_frames - tx0, 200U * 7U);    // 6 MIT + 1 mode per cycle
  const uint64_t rx = rig.bus.frames_on_bus() - on_bus0 - 200U * 7U;
  // emulator: 10 frames at 200 Hz + 6 at 40 Hz = 2240 frames/s
  EXPECT_NEAR(static_cast<double>(rx), 2240.0, 20.0);
}

}  // namespace
}  // namespace openmaster::devices
