// The thermal model with its documented defaults against the paper's wrist figures
// (paper-numbers.md "Wrist characterisation"), and the protection states.
#include "leader/thermal.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "leader/wrist_controller.hpp"
#include "plants.hpp"

namespace openmaster::leader {
namespace {

constexpr double kDt = 0.005;  // 200 Hz
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const WristConfig kWrist{};
// True current of a 1.5 A command (drive-reported/commanded ratio 0.631).
const double kTrue15 = kWrist.current_limit_a * kWrist.current_ratio;

// Runs `seconds` with the current on for `on` of every 100 samples; returns the peak estimate.
double run_duty(ThermalModel& m, double seconds, int on, double current_a) {
  double peak = m.status().estimate_c;
  const int n = static_cast<int>(std::lround(seconds / kDt));
  for (int k = 0; k < n; ++k) {
    m.update((k % 100) < on ? current_a : 0.0, kDt, kNaN);
    peak = std::max(peak, m.status().estimate_c);
  }
  return peak;
}

TEST(ThermalModel, CurrentOnHoldingReproducesPaper37To52In2Min) {
  ThermalConfig c = kWrist.thermal;
  c.cutoff_c = 100.0;  // observe the unprotected rise, as in the paper's baseline
  c.derate_start_c = 100.0;
  ThermalModel m(c, 200.0);
  m.reset(37.0);
  (void)run_duty(m, 120.0, 89, kTrue15);
  EXPECT_NEAR(m.status().estimate_c, 52.0, 1.0);
  EXPECT_NEAR(m.status().duty, 0.89, 0.005);
  EXPECT_NEAR(m.status().mean_loss_w, 2.7, 0.1);  // paper: 2.7 W
}

TEST(ThermalModel, MotionGatedDutyStaysNear36For8Min) {
  ThermalModel m(kWrist.thermal, 200.0);
  m.reset(36.0);
  const double peak = run_duty(m, 8 * 60.0, 11, kTrue15);
  EXPECT_LT(peak, 40.0);
  EXPECT_NEAR(m.status().estimate_c, 36.0, 1.0);  // paper: ≈36 °C over 8 min
  EXPECT_NEAR(m.status().duty, 0.11, 0.005);
  EXPECT_NEAR(m.status().mean_loss_w, 0.3, 0.05);  // paper: 0.3 W
  EXPECT_EQ(m.status().state, ThermalState::kNormal);
}

TEST(ThermalModel, ContinuousLimitCurrentReachesCutOffWithHysteresis) {
  ThermalModel m(kWrist.thermal, 200.0);
  m.reset(36.0);
  ASSERT_GT(m.steady_state_c(kTrue15), kWrist.thermal.cutoff_c);
  double t_derate = -1, t_cut = -1;
  for (int k = 0; k < 200 * 600 && t_cut < 0; ++k) {
    const auto& st = m.update(kTrue15, kDt, kNaN);
    if (st.state == ThermalState::kDerating && t_derate < 0) {
      t_derate = k * kDt;
      EXPECT_GE(st.estimate_c, kWrist.thermal.derate_start_c);
    }
    if (st.state == ThermalState::kDerating) {
      EXPECT_LT(st.limit_fraction, 1.0);
      EXPECT_GE(st.limit_fraction, kWrist.thermal.derate_min_fraction);
    }
    if (st.state == ThermalState::kCutOff) {
      t_cut = k * kDt;
      EXPECT_GE(st.estimate_c, 48.0);
      EXPECT_EQ(st.limit_fraction, 0.0);
    }
  }
  ASSERT_GT(t_derate, 0.0);
  ASSERT_GT(t_cut, t_derate);
  EXPECT_LT(t_cut, 120.0);
  // Cooling: stays cut off until 3 K below the threshold.
  double left_at = -1;
  for (int k = 0; k < 200 * 600 && left_at < 0; ++k) {
    const auto& st = m.update(0.0, kDt, kNaN);
    if (st.state != ThermalState::kCutOff) left_at = st.estimate_c;
  }
  ASSERT_GT(left_at, 0.0);
  EXPECT_LT(left_at, 48.0 - kWrist.thermal.hysteresis_c);
  EXPECT_GT(left_at, 48.0 - kWrist.thermal.hysteresis_c - 0.01);
}

TEST(ThermalModel, ReportedTemperatureProtectsWhenHotter) {
  ThermalModel m(kWrist.thermal, 200.0);
  m.reset(36.0);
  EXPECT_EQ(m.update(0.0, kDt, 49.0).state, ThermalState::kCutOff);
  EXPECT_EQ(m.status().protect_c, 49.0);
}

TEST(ThermalModel, DutyWindowForgetsOldSamples) {
  ThermalConfig c = kWrist.thermal;
  c.duty_window_s = 1.0;
  ThermalModel m(c, 200.0);
  for (int k = 0; k < 400; ++k) m.update(1.0, kDt, kNaN);
  EXPECT_DOUBLE_EQ(m.status().duty, 1.0);
  for (int k = 0; k < 100; ++k) m.update(0.0, kDt, kNaN);
  EXPECT_NEAR(m.status().duty, 0.5, 1e-12);
  for (int k = 0; k < 100; ++k) m.update(0.0, kDt, kNaN);
  EXPECT_DOUBLE_EQ(m.status().duty, 0.0);
  EXPECT_NEAR(m.status().mean_loss_w, 0.0, 1e-9);
}

// Closed loop on the wrist plant: current-on holding at rest heats the motor; derating holds it
// below the cut-off (the limit falls as it heats); without derating it reaches the cut-off and the
// output drops to zero. Motion-gated holding with the operator moving ≈11 % of the time stays
// below 40 °C for 8 min.
TEST(WristThermal, CurrentOnDeratesOrCutsOffMotionGatedStaysCool) {
  for (bool derate : {true, false}) {
    SCOPED_TRACE(derate);
    WristConfig c;
    c.mode = WristMode::kCurrentOn;
    if (!derate) c.thermal.derate_start_c = c.thermal.cutoff_c;
    WristAxisController ctl(c, 0);
    test::WristAxisPlant plant;
    int64_t t = 0;
    bool cut = false, derated = false;
    double peak = 0.0;
    for (int k = 0; k < 200 * 300 && !cut; ++k, t += 5'000'000) {
      const auto fb = plant.feedback(t);
      const double i = ctl.update(fb, {ctl.joint_angle(fb.angle_rad), 0.0}, t);
      plant.step(i, -plant.kt * plant.ratio * i + plant.gravity_nm, kDt);  // hand holds still
      cut = ctl.status().thermal.state == ThermalState::kCutOff;
      derated = derated || ctl.status().thermal.state == ThermalState::kDerating;
      peak = std::max(peak, ctl.status().thermal.estimate_c);
    }
    EXPECT_GT(ctl.status().thermal.duty, 0.85);
    if (derate) {
      EXPECT_TRUE(derated);
      EXPECT_FALSE(cut);
      EXPECT_LT(peak, c.thermal.cutoff_c);
      EXPECT_GT(peak, c.thermal.derate_start_c);
      EXPECT_LT(std::abs(ctl.status().command_a), 0.8 * c.current_on_a);
    } else {
      ASSERT_TRUE(cut);
      EXPECT_EQ(ctl.status().command_a, 0.0);
      EXPECT_LT(static_cast<double>(t) * 1e-9, 120.0);
    }
  }
  {
    WristConfig c;
    WristAxisController ctl(c, 0);
    test::WristAxisPlant plant;
    int64_t t = 0;
    double peak = 0.0;
    for (int k = 0; k < 200 * 480; ++k, t += 5'000'000) {
      const auto fb = plant.feedback(t);
      const double i = ctl.update(fb, {ctl.joint_angle(fb.angle_rad), 0.0}, t);
      // The hand twists back and forth 0.5 s out of every 5 s, holds still otherwise.
      const int phase = k % 1000;
      const double v_hand = phase < 50 ? 1.0 : (phase >= 500 && phase < 550 ? -1.0 : 0.0);
      const bool holding = v_hand != 0.0;
      for (int s = 0; s < 5; ++s) {
        plant.step(i, holding ? 0.05 * (v_hand - plant.velocity) : 0.0, 1e-3);
      }
      peak = std::max(peak, ctl.status().thermal.estimate_c);
    }
    EXPECT_LT(peak, 40.0);
    EXPECT_LT(ctl.status().thermal.duty, 0.25);
    EXPECT_GT(ctl.status().thermal.duty, 0.05);
    EXPECT_EQ(ctl.status().thermal.state, ThermalState::kNormal);
  }
}

}  // namespace
}  // namespace openmaster::leader
