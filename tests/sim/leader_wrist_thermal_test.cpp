// Wrist motor model and thermal behaviour: the motor model alone against the paper's numbers,
// then 8 simulated minutes of wrist holding with the leader's wrist controller in the loop.
#include <gtest/gtest.h>

#include <array>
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
  double duty = 0;            // share of time with current flowing (truth), both wrist axes
  double loss_w = 0;          // mean copper loss per motor, W
  double t_max_c = 0;         // peak case temperature (truth, every physics step), °C
  double reported_max_c = 0;  // max drive-reported temperature (whole °C), °C
  double cutoff_at_s = -1;    // first time the controller's protection cut the current, s
  int cutoffs = 0;            // number of cut-off episodes
};

TEST(WristHolding, MotionGatedVersusCurrentOnOverEightMinutes) {
  // One 8-minute run of the simulated console, both hands holding still with a wrist twist every
  // 15 s: the right wrist runs the earlier current-on law (1.5 A, only the 48 °C cut-off), the
  // left the motion-gated law. Same operator, same motors, same time.
  constexpr int kOn = kArmRight, kGated = kArmLeft;
  constexpr double kMinutes = 8.0;
  test::ControlledRig::Options o;
  o.op.script = OperatorScript::kHold;
  o.op.duration_s = 60.0 * kMinutes;
  o.op.hold_twist_interval_s = 15.0;
  o.op.hands = {true, true};
  o.arm_wrist_mode[kOn] = leader::WristMode::kCurrentOn;
  o.arm_wrist_mode[kGated] = leader::WristMode::kMotionGated;
  test::ControlledRig rig(o);
  std::array<HoldResult, kRigArms> r{};
  std::array<std::array<bool, 2>, kRigArms> was_cut{};
  // What the controller sees from the drives, every control cycle.
  rig.scheduler().add_node("probe", 5'000'000, [&](int64_t) {
    for (int a = 0; a < kRigArms; ++a) {
      for (int k = 0; k < 2; ++k) {
        devices::WristFeedback fb;
        if (rig.console().wrist(a, k).read(fb)) {
          auto& x = r[static_cast<std::size_t>(a)];
          x.reported_max_c = std::max(x.reported_max_c, fb.temperature_c);
        }
      }
    }
  });
  const int64_t chunk = core::s_to_ns(0.1);
  const int chunks = static_cast<int>(600.0 * kMinutes);
  for (int s = 0; s < chunks; ++s) {
    rig.scheduler().run_for(chunk);
    for (int a = 0; a < kRigArms; ++a) {
      const auto ai = static_cast<std::size_t>(a);
      for (int k = 0; k < 2; ++k) {
        const bool cut = rig.wrist(a, k).status().thermal.state == leader::ThermalState::kCutOff;
        if (cut && !was_cut[ai][static_cast<std::size_t>(k)]) {
          ++r[ai].cutoffs;
          if (r[ai].cutoff_at_s < 0) r[ai].cutoff_at_s = 0.1 * (s + 1);
        }
        was_cut[ai][static_cast<std::size_t>(k)] = cut;
      }
    }
  }
  for (int a = 0; a < kRigArms; ++a) {
    for (int k = 0; k < 2; ++k) {
      const WristMotorModel& m = rig.world().wrist_motor(a, k);
      auto& x = r[static_cast<std::size_t>(a)];
      x.duty += 0.5 * m.current_on_time_s() / m.elapsed_s();
      x.loss_w += 0.5 * m.copper_energy_j() / m.elapsed_s();
      x.t_max_c = std::max(x.t_max_c, m.peak_temperature_c());
    }
  }
  const HoldResult& on = r[kOn];
  const HoldResult& gated = r[kGated];
  std::printf(
      "holding 8 min — motion-gated: duty %.1f %%, loss %.3f W/motor, peak %.2f °C; current-on: "
      "duty %.1f %%, loss %.3f W/motor, peak %.2f °C (reported max %.0f °C), first cut-off at "
      "%.1f s, %d cut-offs; loss ratio %.1f\n",
      100 * gated.duty, gated.loss_w, gated.t_max_c, 100 * on.duty, on.loss_w, on.t_max_c,
      on.reported_max_c, on.cutoff_at_s, on.cutoffs, on.loss_w / gated.loss_w);
  EXPECT_LE(gated.duty, 0.15);
  EXPECT_GT(gated.duty, 0.0) << "the gate must open while the hand turns the wrist";
  EXPECT_GE(on.loss_w, 5.0 * gated.loss_w);
  // Current-on heats the case across 48 °C; the protection acts on what the controller knows:
  // the drive's reported temperature (whole degrees, truncated) and its own estimate from the
  // reported current — so it cuts the current once the case has reached 48 °C, within one
  // control cycle, and not before.
  EXPECT_GE(on.t_max_c, 48.0);
  EXPECT_LT(on.t_max_c, 48.1) << "the cut-off must act within a control cycle of the crossing";
  EXPECT_GE(on.reported_max_c, 48.0);
  EXPECT_GT(on.cutoff_at_s, 0.0);
  EXPECT_LT(on.cutoff_at_s, 120.0);
  EXPECT_GT(on.duty, 0.3) << "after each cool-down the current-on law switches the current back on";
  EXPECT_LT(gated.t_max_c, 40.0);
  EXPECT_EQ(gated.cutoffs, 0);
}

}  // namespace
}  // namespace openmaster::sim
