// RCM controller in a pure kinematic closed loop: the commanded joints are fed back as the
// measured ones (plus, where stated, a first-order servo model of the arm).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

#include "follower/rcm_controller.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::follower {
namespace {

constexpr double kPi = std::numbers::pi;

struct Trace {
  std::vector<Vec3> target, tip;
  std::vector<double> roll_target, roll;
  double rcm_cmd_max_m = 0.0;
  double rcm_meas_max_m = 0.0;
  bool within_limits = true;
  bool velocity_ok = true;
};

struct TargetSample {
  Vec3 tip;
  double roll;
};

// Runs `seconds` at 1 kHz; targets are sampled at 200 Hz (zero-order hold, like the adapter).
// servo_tau_s > 0 passes the commanded joints through a first-order servo model.
Trace run(RcmController& c, const std::function<TargetSample(double)>& target, double seconds,
          double servo_tau_s = 0.0) {
  Trace tr;
  const int steps = static_cast<int>(std::lround(seconds * 1000.0));
  tr.target.reserve(static_cast<std::size_t>(steps));
  tr.tip.reserve(static_cast<std::size_t>(steps));
  FollowerFeedback fb;
  fb.q_rad = c.output().q_cmd_rad;
  link::ToolTarget tt;
  tt.hold = false;
  TargetSample cur = target(0.0);
  const double a_servo = servo_tau_s > 0.0 ? 1.0 - std::exp(-0.001 / servo_tau_s) : 1.0;
  for (int k = 0; k < steps; ++k) {
    const double t = k * 1e-3;
    if (k % 5 == 0) {
      cur = target(t);
      tt.tip_F_m = {cur.tip.x(), cur.tip.y(), cur.tip.z()};
      tt.roll_rad = cur.roll;
      c.set_target(tt);
    }
    const RcmOutput& out = c.step(fb);
    for (int i = 0; i < kFr3Joints; ++i) {
      const auto j = static_cast<std::size_t>(i);
      if (out.q_cmd_rad[i] < kFr3QMin[j] || out.q_cmd_rad[i] > kFr3QMax[j])
        tr.within_limits = false;
      if (std::abs(out.qd_cmd_rad_s[i]) > kFr3DqMax[j]) tr.velocity_ok = false;
    }
    fb.q_rad += a_servo * (out.q_cmd_rad - fb.q_rad);
    tr.target.push_back(cur.tip);
    tr.roll_target.push_back(cur.roll);
    tr.tip.push_back(out.tip_measured_F_m);
    tr.roll.push_back(out.roll_measured_rad);
    if (t > 0.5) {  // after the first transient
      tr.rcm_cmd_max_m = std::max(tr.rcm_cmd_max_m, out.rcm_deviation_cmd_m);
      tr.rcm_meas_max_m = std::max(tr.rcm_meas_max_m, out.rcm_deviation_m);
    }
  }
  return tr;
}

// Best-aligning pure delay (ms) between the target and the tip, over samples after `from_s`.
int best_delay_ms(const Trace& tr, double from_s, double* rms_m = nullptr) {
  const auto from = static_cast<std::size_t>(from_s * 1000.0);
  int best = 0;
  double best_err = 1e300;
  for (int d = 0; d <= 400; ++d) {
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t k = from; k < tr.tip.size(); ++k) {
      sum += (tr.tip[k] - tr.target[k - static_cast<std::size_t>(d)]).squaredNorm();
      ++n;
    }
    if (sum < best_err) {
      best_err = sum;
      best = d;
      if (rms_m != nullptr) *rms_m = std::sqrt(sum / static_cast<double>(n));
    }
  }
  return best;
}

struct Bench {
  RcmConfig rcm;
  ArmConfig arm;
  InstrumentConfig inst;
  Vec3 start() const {
    RcmController c(rcm, arm, inst);
    return c.output().tip_measured_F_m;
  }
};

TEST(Rcm, HomePoseHasTheShaftThroughTheTrocarAndZeroRoll) {
  const Bench b;
  RcmController c(b.rcm, b.arm, b.inst);
  EXPECT_NEAR((c.output().tip_measured_F_m - Vec3(0.5545, 0.0, 0.2245)).norm(), 0.0, 1e-4);
  EXPECT_NEAR(c.output().roll_measured_rad, 0.0, 1e-9);
  EXPECT_LT(c.output().rcm_deviation_m, 1e-4);
}

TEST(Rcm, HoldsStillAtHomeWithAHoldTarget) {
  const Bench b;
  RcmController c(b.rcm, b.arm, b.inst);
  const Vec3 p0 = c.output().tip_measured_F_m;
  FollowerFeedback fb;
  fb.q_rad = c.output().q_cmd_rad;
  link::ToolTarget hold;
  hold.hold = true;
  hold.tip_F_m = {0.7, 0.1, 0.1};  // ignored: a hold never moves toward its tip field
  c.set_target(hold);
  for (int k = 0; k < 2000; ++k) fb.q_rad = c.step(fb).q_cmd_rad;
  EXPECT_LT((c.output().tip_measured_F_m - p0).norm(), 1e-5);
  EXPECT_TRUE(c.output().holding);
}

TEST(Rcm, CircleKeepsTheShaftOnTheTrocar) {
  const Bench b;
  RcmController c(b.rcm, b.arm, b.inst);
  const Vec3 p0 = c.output().tip_measured_F_m;
  // 3 cm diameter circle at 0.2 Hz in the horizontal plane, ±2 cm depth at 0.1 Hz, ±0.5 rad roll.
  auto target = [&](double t) {
    const double w = 2 * kPi * 0.2, r = 0.015;
    const double ramp = std::min(1.0, t / 1.0);
    return TargetSample{p0 + ramp * Vec3(r * std::sin(w * t), r * (1 - std::cos(w * t)),
                                         -0.02 * std::sin(2 * kPi * 0.1 * t)),
                        ramp * 0.5 * std::sin(2 * kPi * 0.15 * t)};
  };
  const Trace tr = run(c, target, 12.0);
  EXPECT_LT(tr.rcm_cmd_max_m, 0.5e-3);
  EXPECT_LT(tr.rcm_meas_max_m, 0.5e-3);
  EXPECT_TRUE(tr.within_limits);
  EXPECT_TRUE(tr.velocity_ok);
  double rms = 0.0;
  const int d = best_delay_ms(tr, 3.0, &rms);
  RecordProperty("circle_delay_ms", d);
  EXPECT_GT(d, 190);
  EXPECT_LT(rms, 1e-3);  // after removing the delay the tip follows the circle closely
  std::printf("circle: rcm max %.2f um (cmd) , delay %d ms, rms after delay %.3f mm\n",
              tr.rcm_cmd_max_m * 1e6, d, rms * 1e3);
}

TEST(Rcm, LineKeepsTheShaftOnTheTrocar) {
  const Bench b;
  RcmController c(b.rcm, b.arm, b.inst);
  const Vec3 p0 = c.output().tip_measured_F_m;
  // Reversing 6 cm line at 25 mm/s (triangle wave), oblique in x/y.
  auto target = [&](double t) {
    const double period = 4.8, amp = 0.03;
    const double ph = std::fmod(t, period) / period;
    const double s = ph < 0.5 ? 4 * ph - 1 : 3 - 4 * ph;  // −1 … 1
    const double ramp = std::min(1.0, t / 1.2);
    return TargetSample{p0 + ramp * amp * s * Vec3(0.8, 0.6, 0.0), 0.0};
  };
  const Trace tr = run(c, target, 10.0);
  EXPECT_LT(tr.rcm_cmd_max_m, 0.5e-3);
  EXPECT_TRUE(tr.within_limits);
  std::printf("line: rcm max %.2f um (cmd)\n", tr.rcm_cmd_max_m * 1e6);
}

// Lag of the default response. The kinematic loop alone adds the IK's ~1/K and the 200 Hz hold to
// the filter's tau; with a stiff position servo in the loop (first-order, 12 ms, follower.md
// §3.3) the chain reproduces the paper's platform: tip ≈ 220–240 ms behind the target.
TEST(Rcm, DefaultResponseReproducesThePlatformLag) {
  const Bench b;
  auto line = [](const Vec3& p0) {
    return [p0](double t) {
      const double period = 8.0, amp = 0.03;
      const double ph = std::fmod(t, period) / period;
      const double s = ph < 0.5 ? 4 * ph - 1 : 3 - 4 * ph;
      return TargetSample{p0 + amp * std::min(1.0, t / 2.0) * s * Vec3(1, 0, 0), 0.0};
    };
  };
  {
    RcmController c(b.rcm, b.arm, b.inst);
    const Trace tr = run(c, line(c.output().tip_measured_F_m), 16.0);
    const int d = best_delay_ms(tr, 4.0);
    std::printf("default response, kinematic loop: delay %d ms\n", d);
    EXPECT_GE(d, 220);
    EXPECT_LE(d, 240);
  }
  {
    RcmController c(b.rcm, b.arm, b.inst);
    const Trace tr = run(c, line(c.output().tip_measured_F_m), 16.0, 0.012);
    const int d = best_delay_ms(tr, 4.0);
    std::printf("default response, with a 12 ms servo: delay %d ms\n", d);
    EXPECT_GE(d, 220);
    EXPECT_LE(d, 240);
  }
}

TEST(Rcm, FastResponseAndSettableTau) {
  Bench b;
  b.rcm.response = Response::kFast;
  auto circle = [](const Vec3& p0) {
    return [p0](double t) {
      const double w = 2 * kPi * 0.2, r = 0.015, ramp = std::min(1.0, t);
      return TargetSample{p0 + ramp * Vec3(r * std::sin(w * t), r * (1 - std::cos(w * t)), 0), 0.0};
    };
  };
  RcmController fast(b.rcm, b.arm, b.inst);
  EXPECT_DOUBLE_EQ(fast.tau_s(), 0.0);
  Trace tr = run(fast, circle(fast.output().tip_measured_F_m), 8.0);
  double rms = 0.0;
  int d = best_delay_ms(tr, 2.0, &rms);
  std::printf("fast: delay %d ms, rms after delay %.4f mm\n", d, rms * 1e3);
  EXPECT_LE(d, 20);
  EXPECT_LT(rms, 0.3e-3);

  b.rcm.response = Response::kLag;
  RcmController slow(b.rcm, b.arm, b.inst);
  slow.set_tau(0.1);
  tr = run(slow, circle(slow.output().tip_measured_F_m), 8.0);
  d = best_delay_ms(tr, 2.0);
  EXPECT_GT(d, 95);
  EXPECT_LT(d, 125);
}

TEST(Rcm, UnreachableTargetsAreClampedAndJointsStayWithinLimits) {
  const Bench b;
  RcmController c(b.rcm, b.arm, b.inst);
  const Vec3 p_T = c.port().p_FP();
  // Sweep far outside the cone and depth range, and roll past the range.
  auto target = [&](double t) {
    const double w = 2 * kPi * 0.5;
    return TargetSample{p_T + Vec3(0.3 * std::sin(w * t), 0.3 * std::cos(w * t), -0.4), 6.0};
  };
  const Trace tr = run(c, target, 6.0);
  EXPECT_TRUE(tr.within_limits);
  EXPECT_TRUE(tr.velocity_ok);
  EXPECT_TRUE(c.output().clamped);
  EXPECT_LE(c.output().roll_filtered_rad, b.rcm.roll_max_rad);
  EXPECT_LE((c.output().tip_filtered_F_m - p_T).norm(), b.arm.depth_max_m + 1e-12);
}

TEST(Rcm, JointAtItsLimitNeverTakesTheShaftOffTheTrocar) {
  // The right arm's start posture in the simulated procedure scene (elbow folded, joint 4 at
  // -2.61 rad of its -3.04 rad limit), trocar 0.10 m above the tip. Moving the tip outward and
  // up folds the elbow onto its limit; the controller must then solve with the other joints or
  // refuse the step (unreachable), never keep following with the shaft off the trocar.
  Bench b;
  b.arm.q_home_rad = {0.034, -0.471, 0.227, -2.609, -0.702, 2.383, 0.785};
  Fr3Model model(b.inst);
  Fr3Frames f;
  Fr3Vector q0;
  for (int i = 0; i < kFr3Joints; ++i) q0[i] = b.arm.q_home_rad[static_cast<std::size_t>(i)];
  model.forward(q0, f);
  const Vec3 z = f.X_FE.linear().col(2);
  const Vec3 p_FP = f.X_FE.translation() + (b.inst.shaft_length_m - 0.10) * z;
  Vec3 x = Vec3::UnitX() - z.dot(Vec3::UnitX()) * z;
  x.normalize();
  Mat3 R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  const core::Quat q_FP(R);
  for (int i = 0; i < 3; ++i) b.arm.trocar_F_m[static_cast<std::size_t>(i)] = p_FP[i];
  b.arm.port_F_xyzw = {q_FP.x(), q_FP.y(), q_FP.z(), q_FP.w()};
  RcmController c(b.rcm, b.arm, b.inst);
  ASSERT_LT(c.output().rcm_deviation_m, 1e-6);
  const Vec3 p0 = c.output().tip_measured_F_m;
  bool refused = false;
  double rcm_max_m = 0.0;
  auto target = [&](double t) {
    refused = refused || c.output().unreachable;
    rcm_max_m = std::max(rcm_max_m, c.output().rcm_deviation_cmd_m);
    return TargetSample{p0 + std::min(1.0, t / 2.0) * Vec3(0.05, 0.04, 0.02), 0.0};
  };
  const Trace tr = run(c, target, 3.0);
  EXPECT_TRUE(tr.within_limits);
  EXPECT_TRUE(tr.velocity_ok);
  EXPECT_LT(rcm_max_m, RcmController::kRcmToleranceM + 1e-9);
  EXPECT_LT(tr.rcm_cmd_max_m, RcmController::kRcmToleranceM + 1e-9);
  // Either the target is reached through the trocar or the step was refused (hold upstream).
  const double err_m = (c.output().tip_measured_F_m - tr.target.back()).norm();
  EXPECT_TRUE(refused || err_m < 2e-3) << "tip error " << err_m << " m";
}

TEST(Rcm, StepAllocatesNothing) {
  const Bench b;
  RcmController c(b.rcm, b.arm, b.inst);
  FollowerFeedback fb;
  fb.q_rad = c.output().q_cmd_rad;
  link::ToolTarget tt;
  tt.hold = false;
  tt.tip_F_m = {0.56, 0.01, 0.22};
  c.set_target(tt);
  fb.q_rad = c.step(fb).q_cmd_rad;  // warm-up
  test::AllocGuard guard;
  for (int k = 0; k < 10; ++k) fb.q_rad = c.step(fb).q_cmd_rad;
  EXPECT_EQ(guard.allocations(), 0);
}

}  // namespace
}  // namespace openmaster::follower
