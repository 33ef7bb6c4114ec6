// Wrist motor model and thermal behaviour: the motor model alone against the paper's numbers,
// then 8 simulated minutes of wrist holding with the leader's wrist controller in the loop.
#include <gtest/gtest.h>

#include <cstdio>

#include "leader_test_harness.hpp"
#include "sim/leader_motor.hpp"

namespace openmaster::sim {
namespace {

TEST(WristMotorModel, CurrentScalingLimitAndTorque) {
  WristMotorModel m;
  m.command(1.0);
  EXPECT_NEAR(m.delivered_a(), 0.631, 1e-12);
  EXPECT_NEAR(m.torque_nm(), 0.0613 * 0.631, 1e-12);
  m.command(-3.0);
  EXPECT_DOUBLE_EQ(m.commanded_a(), -1.5);
  EXPECT_NEAR(m.delivered_a(), -1.5 * 0.631, 1e-12);
  EXPECT_NEAR(m.copper_loss_w(), 1.5 * std::pow(1.5 * 0.631, 2), 1e-12);
}

TEST(WristMotorModel, CurrentOnHoldingHeats37To52InTwoMinutes) {
  WristMotorModel m;
  EXPECT_DOUBLE_EQ(m.temperature_c(), 37.0);
  m.command(1.5);  // the current-on controller's holding current
  for (int k = 0; k < 120 * 200; ++k) m.step(0.005);
  std::printf("current-on: %.2f W per motor, case %.1f °C after 120 s\n", m.copper_loss_w(),
              m.temperature_c());
  EXPECT_GT(m.temperature_c(), 50.0);
  EXPECT_LT(m.temperature_c(), 54.0);
  EXPECT_NEAR(m.current_on_time_s(), 120.0, 1e-6);
}

TEST(WristMotorModel, LowLossKeepsTheCaseNear36) {
  WristMotorModel m;
  // 0.15 W per motor (the motion-gated 0.3 W for the pair) for 8 min.
  const double i_cmd = std::sqrt(0.15 / m.config().winding_resistance_ohm) / 0.631;
  m.command(i_cmd);
  double t_max = 0;
  for (int k = 0; k < 480 * 200; ++k) {
    m.step(0.005);
    t_max = std::max(t_max, m.temperature_c());
  }
  EXPECT_NEAR(m.temperature_c(), 36.0, 0.6);
  EXPECT_LE(t_max, 37.0 + 1e-9);
}

struct HoldResult {
  double duty = 0;     // share of time with current flowing (truth), both axes of the right arm
  double loss_w = 0;   // mean copper loss per motor, W
  double t_max_c = 0;  // max case temperature, °C
  double reported_max_c = 0;  // max drive-reported temperature (1 °C steps), °C
  bool cutoff = false;        // controller protection cut the current
};

HoldResult hold(leader::WristMode mode, double minutes) {
  test::ControlledRig::Options o;
  o.op.script = OperatorScript::kHold;
  o.op.duration_s = 60.0 * minutes;
  o.op.hold_twist_interval_s = 15.0;  // the hand turns the wrist now and then
  o.op.hands = {true, false};
  o.wrist_mode = mode;
  test::ControlledRig rig(o);
  HoldResult r;
  const int64_t chunk = core::s_to_ns(1.0);
  for (int s = 0; s < static_cast<int>(60.0 * minutes); ++s) {
    rig.scheduler().run_for(chunk);
    for (int k = 0; k < 2; ++k) {
      r.t_max_c = std::max(r.t_max_c, rig.world().wrist_motor(kArmRight, k).temperature_c());
      devices::WristFeedback fb;
      if (rig.console().wrist(kArmRight, k).read(fb)) {
        r.reported_max_c = std::max(r.reported_max_c, fb.temperature_c);
      }
      r.cutoff = r.cutoff ||
                 rig.wrist(kArmRight, k).status().thermal.state == leader::ThermalState::kCutOff;
    }
  }
  for (int k = 0; k < 2; ++k) {
    const WristMotorModel& m = rig.world().wrist_motor(kArmRight, k);
    r.duty += 0.5 * m.current_on_time_s() / m.elapsed_s();
    r.loss_w += 0.5 * m.copper_energy_j() / m.elapsed_s();
  }
  return r;
}

TEST(WristHolding, MotionGatedVersusCurrentOnOverEightMinutes) {
  // Motion-gated over the full 8 min; the current-on comparison needs only until it has crossed
  // 48 °C (about 70 s), so it runs 3 min to keep the suite fast.
  const HoldResult gated = hold(leader::WristMode::kMotionGated, 8.0);
  const HoldResult on = hold(leader::WristMode::kCurrentOn, 3.0);
  std::printf(
      "holding — motion-gated (8 min): duty %.1f %%, loss %.3f W/motor, max %.1f °C; current-on (3 "
      "min): "
      "duty %.1f %%, loss %.3f W/motor, max %.1f °C (reported %.0f °C), cut-off %s\n",
      100 * gated.duty, gated.loss_w, gated.t_max_c, 100 * on.duty, on.loss_w, on.t_max_c,
      on.reported_max_c, on.cutoff ? "yes" : "no");
  EXPECT_LE(gated.duty, 0.15);
  EXPECT_GT(gated.duty, 0.0) << "the gate must open while the hand turns the wrist";
  EXPECT_GE(on.loss_w, 5.0 * gated.loss_w);
  // Current-on heats up to the 48 °C protection, which cuts the current: the controller's
  // estimate (same parameters, fed with the drive-reported, quantised current) trips first, at
  // a case temperature within 1 °C of the threshold.
  EXPECT_GT(on.t_max_c, 47.0);
  EXPECT_GE(on.reported_max_c, 47.0);
  EXPECT_TRUE(on.cutoff);
  EXPECT_LT(gated.t_max_c, 40.0);
  EXPECT_FALSE(gated.cutoff);
}

}  // namespace
}  // namespace openmaster::sim
