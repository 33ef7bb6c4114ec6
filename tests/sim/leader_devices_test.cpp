// Simulated devices on the leader rig: interfaces, quantisation, rates, seam, pedal edges,
// config selection, allocation-free cycle.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/config.hpp"
#include "core/units.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::sim {
namespace {

TEST(SimDevices, ConfigFileLoadsStrictlyAndSelectsTheSimBackend) {
  const auto cfg = core::load_file<SimConsoleConfig>(std::string(OPENMASTER_SOURCE_DIR) +
                                                     "/config/sim_console.yaml");
  EXPECT_EQ(cfg.devices, devices::DeviceBackend::kSim);
  SimConsoleConfig bad;
  EXPECT_THROW(core::apply_yaml(bad, "world: {truth: {sed: 3}}", "inline"), core::ConfigError);
  bad.devices = devices::DeviceBackend::kHardware;
  core::SimClock clock;
  EXPECT_THROW(SimConsole(bad, clock, OPENMASTER_SOURCE_DIR), core::ConfigError);
}

TEST(SimDevices, LifecycleAndArmReadWrite) {
  core::SimClock clock;
  SimConsole console(SimConsoleConfig{}, clock, OPENMASTER_SOURCE_DIR);
  devices::LeaderArm& arm = console.arm(kArmRight);
  devices::ArmFeedback fb;
  EXPECT_EQ(arm.state(), devices::DeviceState::kUnconfigured);
  EXPECT_FALSE(arm.read(fb));
  EXPECT_THROW(arm.activate(), std::logic_error);
  arm.configure();
  arm.activate();
  ASSERT_TRUE(arm.read(fb));
  EXPECT_EQ(fb.status_bits & devices::arm_status::kEnabled, devices::arm_status::kEnabled);
  const RigVector q = console.world().q(kArmRight);
  for (std::size_t j = 0; j < 6; ++j) EXPECT_NEAR(fb.q_rad[j], q[j], 1e-5);
  devices::MitCommand cmd;
  cmd.tau_ff_nm[1] = 2.0;
  cmd.kp[2] = 5.0;
  cmd.p_des_rad[2] = q[2] + 0.1;
  ASSERT_TRUE(arm.write(cmd));
  console.world().step();
  const DriveOutput& out = console.world().drive_output(kArmRight);
  EXPECT_NEAR(out.tau_cmd_nm[1], 2.0, 1e-12);
  EXPECT_NEAR(out.tau_applied_nm[1], 2.0 * console.world().drive_scale(kArmRight)[1], 1e-12);
  EXPECT_NEAR(out.tau_cmd_nm[2], 0.5, 1e-9);
  arm.deactivate();
  EXPECT_FALSE(arm.write(cmd));
  console.world().step();
  EXPECT_EQ(console.world().drive_output(kArmRight).tau_applied_nm[1], 0.0);
}

TEST(SimDevices, WristMotorReportsDeliveredCurrentAndTemperature) {
  core::SimClock clock;
  SimConsole console(SimConsoleConfig{}, clock, OPENMASTER_SOURCE_DIR);
  console.activate_all();
  devices::WristMotor& w = console.wrist(kArmLeft, 1);
  ASSERT_TRUE(w.write_current(1.0));
  console.world().step();
  devices::WristFeedback fb;
  ASSERT_TRUE(w.read(fb));
  EXPECT_NEAR(fb.current_a, 0.631, 33.0 / 4096.0);
  EXPECT_EQ(fb.temperature_c, 37.0);
  EXPECT_EQ(fb.temperature_c, std::round(fb.temperature_c));
  ASSERT_TRUE(w.write_current(5.0));  // clamped to 1.5 A
  EXPECT_NEAR(console.world().wrist_motor(kArmLeft, 1).delivered_a(), 1.5 * 0.631, 1e-12);
  // Angle in motor sign (joint = sign · motor).
  const double sign = console.world().config().truth.wrist_motor_sign[1];
  EXPECT_NEAR(fb.angle_rad, sign * console.world().q(kArmLeft)[7], 1e-4);
}

TEST(SimDevices, GraspSensorIs12BitAt167HzAndCrossesTheSeam) {
  core::SimClock clock;
  SimConsoleConfig cfg;
  SimConsole console(cfg, clock, OPENMASTER_SOURCE_DIR);
  LockstepScheduler sched(clock, cfg.scheduler);
  console.attach(sched);
  console.activate_all();
  std::set<double> angles;
  uint64_t count_at_1s = 0;
  int64_t last_stamp = -1;
  double min_dt = 1e9, max_dt = 0;
  for (int k = 0; k < 2000; ++k) {
    // Lever 0 → 20° over 2 s: the right sensor (zero at 350°) crosses 360 → 0.
    console.world().set_grasp_lever_deg(kArmRight, 20.0 * k / 2000.0);
    sched.step();
    devices::GraspSample s;
    if (console.grasp(kArmRight).read(s) && s.stamp_ns != last_stamp) {
      if (last_stamp >= 0) {
        min_dt = std::min(min_dt, core::ns_to_s(s.stamp_ns - last_stamp));
        max_dt = std::max(max_dt, core::ns_to_s(s.stamp_ns - last_stamp));
      }
      last_stamp = s.stamp_ns;
      angles.insert(s.angle_deg);
      EXPECT_GE(s.angle_deg, 0.0);
      EXPECT_LT(s.angle_deg, 360.0);
      const double counts = s.angle_deg / (360.0 / 4096.0);
      EXPECT_NEAR(counts, std::round(counts), 1e-9);
    }
    if (k == 999 && console.grasp(kArmRight).read(s)) count_at_1s = s.count;
  }
  EXPECT_NEAR(static_cast<double>(count_at_1s), 167.0, 1.0);
  EXPECT_GE(min_dt, 0.005);
  EXPECT_LE(max_dt, 0.0070);
  EXPECT_LT(*angles.begin(), 10.0);    // after the seam
  EXPECT_GT(*angles.rbegin(), 349.0);  // before the seam
}

TEST(SimDevices, PedalEdgesAreStampedAtTheTick) {
  core::SimClock clock;
  SimConsoleConfig cfg;
  SimConsole console(cfg, clock, OPENMASTER_SOURCE_DIR);
  LockstepScheduler sched(clock, cfg.scheduler);
  console.attach(sched);
  console.activate_all();
  sched.run_for(core::s_to_ns(0.0105));
  console.world().set_pedal(kArmLeft, true);
  const int64_t t_press = clock.now_ns();
  sched.run_for(core::s_to_ns(0.02));
  console.world().set_pedal(kArmLeft, false);
  const int64_t t_release = clock.now_ns();
  sched.step();
  devices::PedalEvent e;
  ASSERT_TRUE(console.pedal(kArmLeft).poll(e));
  EXPECT_TRUE(e.pressed);
  EXPECT_EQ(e.stamp_ns, t_press);
  ASSERT_TRUE(console.pedal(kArmLeft).poll(e));
  EXPECT_FALSE(e.pressed);
  EXPECT_EQ(e.stamp_ns, t_release);
  EXPECT_FALSE(console.pedal(kArmLeft).poll(e));
  EXPECT_FALSE(console.pedal(kArmRight).poll(e));
}

TEST(SimDevices, OneTickOfTheRigAllocatesNothing) {
  core::SimClock clock;
  SimConsoleConfig cfg;
  SimConsole console(cfg, clock, OPENMASTER_SOURCE_DIR);
  LockstepScheduler sched(clock, cfg.scheduler);
  OperatorConfig oc;
  oc.script = OperatorScript::kProcedure;
  oc.duration_s = 60.0;
  OperatorModel op(console.world(), oc);
  op.attach(sched);
  console.attach(sched);
  console.activate_all();
  sched.run_for(core::s_to_ns(0.1));
  devices::ArmFeedback fb;
  devices::WristFeedback wfb;
  devices::GraspSample gs;
  devices::PedalEvent pe;
  devices::MitCommand cmd;
  openmaster::test::AllocGuard guard;
  for (int k = 0; k < 50; ++k) {
    sched.step();
    (void)console.arm(0).read(fb);
    (void)console.arm(0).write(cmd);
    (void)console.wrist(0, 0).read(wfb);
    (void)console.wrist(0, 0).write_current(0.2);
    (void)console.grasp(0).read(gs);
    (void)console.pedal(0).poll(pe);
  }
  EXPECT_EQ(guard.allocations(), 0);
}

}  // namespace
}  // namespace openmaster::sim
