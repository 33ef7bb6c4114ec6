#include "leader/wrist_controller.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include "core/config.hpp"
#include "plants.hpp"

namespace openmaster::leader {
namespace {

constexpr int64_t kPeriodNs = 5'000'000;  // 200 Hz
constexpr double kDt = 0.005;

TEST(BreakawayTable, ExactAtPosturesAndContinuousBetween) {
  const auto points = default_breakaway_table();
  ASSERT_EQ(points.size(), 13U);
  BreakawayTable table(points, 2.0);
  for (const auto& p : points) {
    const auto c = table.lookup(p.q_rad);
    for (std::size_t a = 0; a < 2; ++a) {
      EXPECT_NEAR(c.gravity_a[a], 0.5 * (p.i_plus_a[a] + p.i_minus_a[a]), 1e-12);  // Eq. (2)
      EXPECT_NEAR(c.friction_a[a], 0.5 * (p.i_plus_a[a] - p.i_minus_a[a]), 1e-12);
    }
  }
  // Continuity: a small step in posture gives a small change, also right next to a posture.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  for (int k = 0; k < 200; ++k) {
    std::array<double, 2> q{u(rng), u(rng)};
    if (k < 13) q = points[static_cast<std::size_t>(k)].q_rad;
    const auto a = table.lookup(q);
    const auto b = table.lookup({q[0] + 1e-7, q[1] - 1e-7});
    for (std::size_t i = 0; i < 2; ++i) {
      EXPECT_NEAR(a.gravity_a[i], b.gravity_a[i], 1e-4);
      EXPECT_NEAR(a.friction_a[i], b.friction_a[i], 1e-4);
    }
  }
}

TEST(BreakawayTable, DefaultFrictionExceedsGravityEverywhere) {
  BreakawayTable table(default_breakaway_table(), 2.0);
  for (double q7 = -1.57; q7 <= 1.57; q7 += 0.1) {
    for (double q8 = -1.57; q8 <= 1.57; q8 += 0.1) {
      const auto c = table.lookup({q7, q8});
      for (std::size_t a = 0; a < 2; ++a) EXPECT_GT(c.friction_a[a], std::abs(c.gravity_a[a]));
    }
  }
}

struct Rig {
  WristConfig config;
  WristAxisController ctl;
  test::WristAxisPlant plant;
  int64_t t = 0;
  explicit Rig(const WristConfig& c, int axis = 0) : config(c), ctl(c, axis) {}
  double last_angle_rad = 0.0;  // the drive angle the last cycle's command was computed from
  // One 200 Hz cycle (plant at 1 kHz). The operator's hand, when holding, drags the handle
  // through a viscous coupling towards hand_velocity; released: no operator torque.
  double cycle(double hand_velocity, bool holding = true) {
    const auto fb = plant.feedback(t);
    last_angle_rad = fb.angle_rad;
    const std::array<double, 2> q_w{ctl.joint_angle(fb.angle_rad), 0.0};
    const double i = ctl.update(fb, q_w, t);
    for (int s = 0; s < 5; ++s) {
      const double op = holding ? 0.05 * (hand_velocity - plant.velocity) : 0.0;
      plant.step(i, op, 1e-3);
    }
    t += kPeriodNs;
    return i;
  }
};

TEST(WristAxisController, NearZeroAfterOneSecondAtRest) {
  Rig rig{WristConfig{}};
  // Operator turns the handle for 1 s, then lets go; friction stops it.
  for (int k = 0; k < 200; ++k) (void)rig.cycle(1.0);
  EXPECT_GT(std::abs(rig.plant.velocity), 0.3);
  EXPECT_EQ(rig.ctl.status().state, WristAxisState::kAssist);
  for (int k = 0; k < 200; ++k) (void)rig.cycle(0.0, false);
  EXPECT_EQ(rig.plant.velocity, 0.0);
  EXPECT_LT(std::abs(rig.ctl.status().command_a), 0.05);
  EXPECT_EQ(rig.ctl.status().state, WristAxisState::kRest);
  // And it stays there (no creep, no chatter).
  for (int k = 0; k < 400; ++k) EXPECT_LT(std::abs(rig.cycle(0.0, false)), 0.05);
}

// The paper's wrist law written out independently of BreakawayTable: Eq. (2) at each measured
// posture k, i_g,k = (i⁺_k + i⁻_k)/2 and i_f,k = (i⁺_k − i⁻_k)/2, then inverse-distance
// (Shepard) weights w_k = 1/|q − q_k|^p over the table (docs/leader.md). Returns {i_g, i_f}.
std::array<double, 2> eq2_currents(const std::vector<BreakawayPoint>& table, double power,
                                   const std::array<double, 2>& q, std::size_t axis) {
  double w_sum = 0.0, g = 0.0, f = 0.0;
  for (const BreakawayPoint& p : table) {
    const double i_g = 0.5 * (p.i_plus_a[axis] + p.i_minus_a[axis]);
    const double i_f = 0.5 * (p.i_plus_a[axis] - p.i_minus_a[axis]);
    const double d = std::hypot(q[0] - p.q_rad[0], q[1] - p.q_rad[1]);
    if (d == 0.0) return {i_g, i_f};
    const double w = 1.0 / std::pow(d, power);
    w_sum += w;
    g += w * i_g;
    f += w * i_f;
  }
  return {g / w_sum, f / w_sum};
}

TEST(WristAxisController, AssistsInTheDirectionOfMotion) {
  for (double hand : {1.0, -1.0}) {
    SCOPED_TRACE(hand);
    const WristConfig c;
    Rig rig{c};
    int assisted = 0;
    for (int k = 0; k < 200; ++k) {
      const double i = rig.cycle(hand);
      if (rig.ctl.status().gate == 1.0) {
        ++assisted;
        EXPECT_GT(i * rig.plant.velocity, 0.0);  // same sign as the motion
        // Gate fully open: i = k_g·i_g(q) + k_f·i_f(q)·d, with q = s·(angle − zero) the posture
        // the command was computed at (q8 = 0 on this rig) and d = the direction of the hand.
        const auto& ax = c.axes[0];
        const std::array<double, 2> q{ax.sign * (rig.last_angle_rad - ax.zero_offset_rad), 0.0};
        const auto [i_g, i_f] = eq2_currents(c.breakaway, c.idw_power, q, 0);
        EXPECT_NEAR(i, c.gravity_gain * i_g + c.friction_gain * i_f * hand, 1e-9) << "k " << k;
        EXPECT_GT(std::abs(i), 0.2);
      }
    }
    EXPECT_GT(assisted, 150);
    // The assistance makes the handle easier to move: faster than without it.
    WristConfig off;
    off.mode = WristMode::kOff;
    Rig bare{off};
    for (int k = 0; k < 200; ++k) (void)bare.cycle(hand);
    EXPECT_GT(std::abs(rig.plant.angle), std::abs(bare.plant.angle) * 1.05);
  }
}

TEST(WristAxisController, GateHasHysteresisAndRamps) {
  WristConfig c;
  Rig rig{c};
  // Velocity between the thresholds from rest: the gate does not open.
  devices::WristFeedback fb;
  fb.velocity_rad_s = 0.5 * (c.gate.on_threshold_rad_s + c.gate.off_threshold_rad_s);
  WristAxisController ctl(c, 1);
  int64_t t = 0;
  for (int k = 0; k < 100; ++k, t += kPeriodNs) {
    fb.stamp_ns = t;
    (void)ctl.update(fb, {0.0, 0.0}, t);
    EXPECT_EQ(ctl.status().gate, 0.0);
  }
  // Above: opens smoothly (no step larger than the ramp allows).
  fb.velocity_rad_s = 1.0;
  double prev = 0.0, max_step = 0.0;
  for (int k = 0; k < 40; ++k, t += kPeriodNs) {
    fb.stamp_ns = t;
    (void)ctl.update(fb, {0.0, 0.0}, t);
    max_step = std::max(max_step, ctl.status().gate - prev);
    prev = ctl.status().gate;
  }
  EXPECT_EQ(prev, 1.0);
  EXPECT_LT(max_step, 1.5 * 1.5 * kDt / c.gate.ramp_in_s);  // smoothstep peak slope 1.5
  // Back between thresholds: stays open.
  fb.velocity_rad_s = 0.5 * (c.gate.on_threshold_rad_s + c.gate.off_threshold_rad_s);
  for (int k = 0; k < 60; ++k, t += kPeriodNs) {
    fb.stamp_ns = t;
    (void)ctl.update(fb, {0.0, 0.0}, t);
  }
  EXPECT_EQ(ctl.status().gate, 1.0);
  // Zero: closes after hold-off + ramp-out.
  fb.velocity_rad_s = 0.0;
  int closed_after = -1;
  for (int k = 0; k < 200 && closed_after < 0; ++k, t += kPeriodNs) {
    fb.stamp_ns = t;
    (void)ctl.update(fb, {0.0, 0.0}, t);
    if (ctl.status().gate == 0.0) closed_after = k;
  }
  ASSERT_GT(closed_after, 0);
  const double closed_s = (closed_after + 1) * kDt;
  EXPECT_GT(closed_s, c.gate.hold_off_s + 0.5 * c.gate.ramp_out_s);
  EXPECT_LT(closed_s, c.gate.hold_off_s + c.gate.ramp_out_s + 0.1);
}

TEST(WristAxisController, CurrentOnHoldsConstantCurrent) {
  WristConfig c;
  c.mode = WristMode::kCurrentOn;
  Rig rig{c};
  for (int k = 0; k < 400; ++k) {
    const double i = rig.cycle(0.0);
    EXPECT_NEAR(std::abs(i), c.current_on_a, 1e-12);
  }
  EXPECT_EQ(rig.ctl.status().state, WristAxisState::kCurrentOn);
}

TEST(WristAxisController, LimitClampsAndSignsApply) {
  WristConfig c;
  c.friction_gain = 20.0;  // would ask for far more than 1.5 A
  c.axes[0].sign = -1.0;
  c.axes[0].zero_offset_rad = 0.2;
  WristAxisController ctl(c, 0);
  EXPECT_DOUBLE_EQ(ctl.joint_angle(0.5), -0.3);
  devices::WristFeedback fb;
  fb.velocity_rad_s = 2.0;
  int64_t t = 0;
  for (int k = 0; k < 100; ++k, t += kPeriodNs) {
    fb.stamp_ns = t;
    const double i = ctl.update(fb, {0.0, 0.0}, t);
    EXPECT_LE(std::abs(i), c.current_limit_a + 1e-12);
  }
  EXPECT_NEAR(ctl.status().command_a, c.current_limit_a, 1e-12);
  EXPECT_NEAR(ctl.status().torque_nm, c.current_limit_a * c.current_ratio * c.kt_nm_per_a, 1e-12);
}

TEST(WristAxisController, BadOrStaleFeedbackZeroesCurrentAndClearsOk) {
  WristConfig c;
  c.mode = WristMode::kCurrentOn;
  struct Case {
    const char* name;
    std::function<void(devices::WristFeedback&, int64_t)> spoil;
    WristFault expected;
  };
  const std::vector<Case> cases = {
      {"nan", [](auto& f, int64_t) { f.angle_rad = std::numeric_limits<double>::quiet_NaN(); },
       WristFault::kNonFinite},
      {"error", [](auto& f, int64_t) { f.error_bits = 0x08; }, WristFault::kDriveError},
      {"stale", [](auto& f, int64_t t) { f.stamp_ns = t - 40'000'000; }, WristFault::kStale},
      {"none", [](auto& f, int64_t) { f.stamp_ns = -1; }, WristFault::kNoFeedback},
  };
  for (const auto& tc : cases) {
    SCOPED_TRACE(tc.name);
    WristAxisController ctl(c, 0);
    devices::WristFeedback fb;
    fb.stamp_ns = 0;
    EXPECT_GT(std::abs(ctl.update(fb, {0.0, 0.0}, 0)), 1.0);
    EXPECT_TRUE(ctl.status().ok);
    const int64_t t = 20 * kPeriodNs;
    fb.stamp_ns = t;
    tc.spoil(fb, t);
    EXPECT_EQ(ctl.update(fb, {0.0, 0.0}, t), 0.0);
    EXPECT_FALSE(ctl.status().ok);
    EXPECT_EQ(ctl.status().fault, tc.expected);
  }
}

TEST(WristAxisController, RejectsInvalidConfig) {
  WristConfig c;
  c.breakaway.clear();
  EXPECT_THROW(WristAxisController(c, 0), core::ConfigError);
  WristConfig d;
  d.gate.off_threshold_rad_s = 1.0;  // above on threshold: no hysteresis
  EXPECT_THROW(WristAxisController(d, 0), core::ConfigError);
  EXPECT_THROW(WristAxisController(WristConfig{}, 2), core::ConfigError);
}

}  // namespace
}  // namespace openmaster::leader
