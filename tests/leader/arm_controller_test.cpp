#include "leader/arm_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "core/config.hpp"
#include "plants.hpp"

namespace openmaster::leader {
namespace {

using test::PendulumArm;
using test::PendulumGravity;

constexpr int64_t kPeriodNs = 5'000'000;  // 200 Hz
constexpr std::array<double, 2> kWrist{0.0, 0.0};

ArmControlConfig pure_gravity() {
  ArmControlConfig c;
  c.gravity_scale.fill(1.0);
  c.bias_torque_nm.fill(0.0);
  c.damping_nm_s_per_rad.fill(0.0);
  c.torque_limit_nm.fill(100.0);
  return c;
}

// Runs the controller at 200 Hz on the plant integrated at 1 kHz.
void run(PendulumArm& arm, ArmController& ctl, double seconds, int64_t& t_ns,
         devices::MitCommand& cmd, const std::function<void()>& per_cycle = {}) {
  const int cycles = static_cast<int>(std::lround(seconds * 200.0));
  for (int k = 0; k < cycles; ++k) {
    (void)ctl.update(arm.feedback(t_ns), kWrist, t_ns, cmd);
    for (int s = 0; s < 5; ++s) arm.step(cmd, 1e-3);
    t_ns += kPeriodNs;
    if (per_cycle) per_cycle();
  }
}

TEST(ArmController, MitCommandHasZeroGainsAndMeasuredVelocity) {
  PendulumArm arm;
  arm.q = {0.1, 0.4, -0.7, 0.2, 0.3, -0.1};
  arm.qd = {0.5, -0.3, 0.2, 0.1, -0.4, 0.6};
  PendulumGravity g(arm);
  ArmController ctl(ArmControlConfig{}, g);
  devices::MitCommand cmd;
  const auto& st = ctl.update(arm.feedback(0), kWrist, 0, cmd);
  EXPECT_EQ(st.state, ArmState::kActive);
  EXPECT_TRUE(st.ok);
  const auto gt = arm.gravity(arm.q);
  const ArmControlConfig c;
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(cmd.kp[i], 0.0);
    EXPECT_EQ(cmd.kd[i], 0.0);
    EXPECT_EQ(cmd.v_des_rad_s[i], arm.qd[i]);
    // Eq. (1) with the right arm's Table III values.
    EXPECT_NEAR(
        cmd.tau_ff_nm[i],
        c.gravity_scale[i] * gt[i] + c.bias_torque_nm[i] - c.damping_nm_s_per_rad[i] * arm.qd[i],
        1e-12);
  }
}

TEST(ArmController, TrueModelWithUnitScaleCancelsGravityExactly) {
  PendulumArm arm;
  PendulumGravity g(arm);
  ArmController ctl(pure_gravity(), g);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  devices::MitCommand cmd;
  for (int trial = 0; trial < 50; ++trial) {
    for (auto& x : arm.q) x = u(rng);
    arm.qd.fill(0.0);
    (void)ctl.update(arm.feedback(trial * kPeriodNs), kWrist, trial * kPeriodNs, cmd);
    const auto a = arm.accel(arm.drive_torque(cmd));
    for (double x : a) EXPECT_NEAR(x, 0.0, 1e-12);
  }
  // Closed loop from rest: the arm stays where it was left (and falls without compensation).
  arm.q = {0.0, 0.6, -1.1, 0.0, 0.0, 0.0};
  arm.qd.fill(0.0);
  const auto q0 = arm.q;
  int64_t t = 0;
  run(arm, ctl, 2.0, t, cmd);
  for (std::size_t i = 0; i < 6; ++i) EXPECT_NEAR(arm.q[i], q0[i], 1e-9);

  auto none = pure_gravity();
  none.gravity_scale.fill(0.0);
  ArmController off(none, g);
  run(arm, off, 0.3, t, cmd);
  EXPECT_GT(std::abs(arm.q[1] - q0[1]), 0.1);
}

TEST(ArmController, DampingRemovesKineticEnergy) {
  PendulumArm arm;
  PendulumGravity g(arm);
  auto c = pure_gravity();
  c.damping_nm_s_per_rad = {0.02, 0.5, 0.2, 0.02, 0.02, 0.03};
  ArmController ctl(c, g);
  arm.q = {0.0, 0.5, -1.0, 0.0, 0.0, 0.0};
  arm.qd = {1.0, 1.0, -1.0, 1.0, -1.0, 1.0};
  const double e0 = arm.kinetic_energy();
  devices::MitCommand cmd;
  int64_t t = 0;
  double e_prev = e0;
  int increases = 0;
  run(arm, ctl, 4.0, t, cmd, [&] {
    const double e = arm.kinetic_energy();
    if (e > e_prev * (1.0 + 1e-6)) ++increases;
    e_prev = e;
  });
  EXPECT_EQ(increases, 0);
  EXPECT_LT(arm.kinetic_energy(), 1e-3 * e0);

  // Without B the energy stays (gravity cancelled, no dissipation in the plant).
  ArmController undamped(pure_gravity(), g);
  arm.qd = {1.0, 1.0, -1.0, 1.0, -1.0, 1.0};
  const double e1 = arm.kinetic_energy();
  run(arm, undamped, 1.0, t, cmd);
  EXPECT_GT(arm.kinetic_energy(), 0.9 * e1);
}

TEST(ArmController, TorqueLimitsClamp) {
  PendulumArm arm;
  arm.q = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  // horizontal: largest gravity torque
  PendulumGravity g(arm);
  auto c = pure_gravity();
  c.gravity_scale.fill(3.0);
  c.torque_limit_nm = {8, 2.0, 1.0, 6.5, 6.5, 6.5};
  ArmController ctl(c, g);
  devices::MitCommand cmd;
  const auto& st = ctl.update(arm.feedback(0), kWrist, 0, cmd);
  const auto gt = arm.gravity(arm.q);
  ASSERT_GT(3.0 * gt[1], 2.0);
  EXPECT_DOUBLE_EQ(cmd.tau_ff_nm[1], 2.0);
  EXPECT_DOUBLE_EQ(cmd.tau_ff_nm[2], 1.0);
  EXPECT_TRUE(st.clamped);
  EXPECT_NEAR(st.torque_nm[1], 3.0 * gt[1], 1e-12);  // unclamped value visible
  for (std::size_t i = 0; i < 6; ++i) EXPECT_LE(std::abs(cmd.tau_ff_nm[i]), c.torque_limit_nm[i]);
}

TEST(ArmController, StaleFeedbackKeepsGravityThenHoldsAfter50ms) {
  PendulumArm arm;
  arm.q = {0.1, 0.6, -1.1, 0.2, 0.0, 0.3};
  PendulumGravity g(arm);
  const ArmControlConfig c;  // Table III right, 50 ms gravity hold, 25 ms stale window
  ArmController ctl(c, g);
  devices::MitCommand cmd;
  int64_t t = 0;
  const auto fb = arm.feedback(t);
  (void)ctl.update(fb, kWrist, t, cmd);
  const auto valid_ff = cmd.tau_ff_nm;
  // Feedback stops arriving (stamp frozen).
  int64_t stale_from = -1, hold_from = -1;
  for (int k = 1; k < 40; ++k) {
    t = k * kPeriodNs;
    const auto& st = ctl.update(fb, kWrist, t, cmd);
    if (st.state == ArmState::kGravityHold && stale_from < 0) {
      stale_from = t;
      EXPECT_EQ(st.fault, ArmFault::kStale);
      EXPECT_FALSE(st.ok);
      for (std::size_t i = 0; i < 6; ++i) {
        EXPECT_EQ(cmd.kp[i], 0.0);
        EXPECT_NEAR(cmd.tau_ff_nm[i], valid_ff[i], 0.05);  // gravity + bias, no damping
      }
    }
    if (st.state == ArmState::kDampedHold && hold_from < 0) hold_from = t;
  }
  ASSERT_GE(stale_from, 0);
  ASSERT_GE(hold_from, 0);
  // Stale after > 25 ms; hold exactly 50 ms after the first invalid cycle.
  EXPECT_GT(static_cast<double>(stale_from) * 1e-9, c.stale_after_s);
  EXPECT_NEAR(static_cast<double>(hold_from - stale_from) * 1e-9, c.gravity_hold_s, 1e-9);
  const auto& st = ctl.status();
  EXPECT_EQ(st.state, ArmState::kDampedHold);
  EXPECT_EQ(st.last_fault, ArmFault::kStale);
  EXPECT_STREQ(arm_fault_name(st.fault), "stale");
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(cmd.kp[i], c.hold_kp_nm_per_rad[i]);
    EXPECT_EQ(cmd.kd[i], c.hold_kd_nm_s_per_rad[i]);
    EXPECT_EQ(cmd.p_des_rad[i], arm.q[i]);
    EXPECT_EQ(cmd.v_des_rad_s[i], 0.0);
  }
  // Fresh feedback again: held for recover_after_s, then Eq. (1).
  int64_t resumed = -1;
  const int64_t back = t + kPeriodNs;
  for (int k = 0; k < 40 && resumed < 0; ++k) {
    t = back + k * kPeriodNs;
    if (ctl.update(arm.feedback(t), kWrist, t, cmd).state == ArmState::kActive) resumed = t;
  }
  ASSERT_GE(resumed, 0);
  EXPECT_NEAR(static_cast<double>(resumed - back) * 1e-9, c.recover_after_s, 1e-9);
  EXPECT_TRUE(ctl.status().ok);
}

TEST(ArmController, InvalidFeedbackReasons) {
  PendulumArm arm;
  PendulumGravity g(arm);
  struct Case {
    const char* name;
    std::function<void(devices::ArmFeedback&)> spoil;
    ArmFault expected;
  };
  const std::vector<Case> cases = {
      {"nan q", [](auto& f) { f.q_rad[2] = std::numeric_limits<double>::quiet_NaN(); },
       ArmFault::kNonFinite},
      {"inf qd", [](auto& f) { f.qd_rad_s[4] = std::numeric_limits<double>::infinity(); },
       ArmFault::kNonFinite},
      {"estop", [](auto& f) { f.status_bits |= devices::arm_status::kEStop; },
       ArmFault::kStatusBits},
      {"comm", [](auto& f) { f.status_bits |= devices::arm_status::kCommError; },
       ArmFault::kStatusBits},
      {"disabled", [](auto& f) { f.status_bits = 0; }, ArmFault::kNotEnabled},
      {"fast", [](auto& f) { f.qd_rad_s[0] = 50.0; }, ArmFault::kVelocity},
      {"none", [](auto& f) { f.stamp_ns = -1; }, ArmFault::kNoFeedback},
  };
  for (const auto& tc : cases) {
    SCOPED_TRACE(tc.name);
    ArmController ctl(ArmControlConfig{}, g);
    devices::MitCommand cmd;
    (void)ctl.update(arm.feedback(0), kWrist, 0, cmd);
    int64_t t = 0;
    ArmState last = ArmState::kActive;
    for (int k = 1; k <= 12; ++k) {
      t = k * kPeriodNs;
      auto fb = arm.feedback(t);
      tc.spoil(fb);
      last = ctl.update(fb, kWrist, t, cmd).state;
      EXPECT_EQ(ctl.status().fault, tc.expected);
      EXPECT_FALSE(ctl.status().ok);
    }
    EXPECT_EQ(last, ArmState::kDampedHold);  // 55 ms after the first bad sample
  }
}

TEST(ArmController, WaitsWithZeroTorqueBeforeFirstFeedback) {
  PendulumArm arm;
  PendulumGravity g(arm);
  ArmController ctl(ArmControlConfig{}, g);
  devices::MitCommand cmd;
  cmd.tau_ff_nm.fill(1.0);
  const auto& st = ctl.update(devices::ArmFeedback{}, kWrist, 0, cmd);
  EXPECT_EQ(st.state, ArmState::kWaiting);
  EXPECT_EQ(st.fault, ArmFault::kNoFeedback);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(cmd.tau_ff_nm[i], 0.0);
    EXPECT_EQ(cmd.kp[i], 0.0);
  }
}

TEST(ArmController, RejectsInvalidConfig) {
  PendulumArm arm;
  PendulumGravity g(arm);
  auto c = pure_gravity();
  c.torque_limit_nm[3] = 0.0;
  EXPECT_THROW(ArmController(c, g), core::ConfigError);
}

}  // namespace
}  // namespace openmaster::leader
