// The patient side in MuJoCo: the RCM controller (src/follower) driving the simulated dual-FR3
// platform with its physical trocars. Tip targets are bench-like motions in the plane normal to
// each port axis, sampled at 200 Hz (zero-order hold, like the adapter's ToolTarget stream); the
// measured tip and RCM deviation are the simulator's ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <numbers>
#include <vector>

#include "follower/fr3.hpp"
#include "follower/rcm_controller.hpp"
#include "sim/follower_platform.hpp"
#include "sim/follower_world.hpp"

namespace openmaster::sim {
namespace {

constexpr double kPi = std::numbers::pi;

struct ArmTrace {
  std::vector<Vec3> target, tip;  // F, m, one per 1 ms step
  std::vector<double> rcm_m;      // true shaft-line distance from the pivot, m
};

struct FollowerRun {
  std::array<ArmTrace, FollowerWorld::kArms> arm;
  bool within_limits = true;  // every commanded joint inside the FR3 position limits
  bool velocity_ok = true;    // every commanded joint velocity inside the FR3 maximum
};

// Start tip and two unit vectors spanning the plane normal to the start shaft, per arm.
struct Frame {
  Vec3 p0, n1, n2;
};

using Motion = std::function<Vec3(const Frame&, double)>;

FollowerRun run_follower(const follower::RcmConfig& rcm, const Motion& motion, double seconds) {
  FollowerWorld world;
  follower::FollowerConfig base;
  base.rcm = rcm;
  const follower::FollowerConfig cfg = follower_config_for(base, world);
  std::array<std::unique_ptr<follower::RcmController>, FollowerWorld::kArms> c;
  std::array<Frame, FollowerWorld::kArms> fr{};
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const auto i = static_cast<std::size_t>(a);
    c[i] = std::make_unique<follower::RcmController>(cfg.rcm, a == 0 ? cfg.right : cfg.left,
                                                     cfg.instrument);
    follower::FollowerFeedback fb;
    EXPECT_TRUE(world.robot(a).read(fb));
    c[i]->reset(fb.q_rad);
    const FollowerTruth t = world.truth(a);
    fr[i].p0 = t.p_FI;
    fr[i].n1 = t.shaft_axis_F.unitOrthogonal();
    fr[i].n2 = t.shaft_axis_F.cross(fr[i].n1);
  }
  FollowerRun out;
  const int steps = static_cast<int>(std::lround(seconds * 1000.0));
  for (auto& a : out.arm) {
    a.target.reserve(static_cast<std::size_t>(steps));
    a.tip.reserve(static_cast<std::size_t>(steps));
    a.rcm_m.reserve(static_cast<std::size_t>(steps));
  }
  std::array<Vec3, FollowerWorld::kArms> held{fr[0].p0, fr[1].p0};
  for (int k = 0; k < steps; ++k) {
    for (int a = 0; a < FollowerWorld::kArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      if (k % 5 == 0) {  // 200 Hz targets
        held[i] = motion(fr[i], k * 1e-3);
        link::ToolTarget tt;
        tt.hold = false;
        tt.tip_F_m = {held[i].x(), held[i].y(), held[i].z()};
        tt.roll_rad = 0.0;
        c[i]->set_target(tt);
      }
      follower::FollowerFeedback fb;
      EXPECT_TRUE(world.robot(a).read(fb));
      const follower::RcmOutput& o = c[i]->step(fb);
      for (int j = 0; j < follower::kFr3Joints; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        if (o.q_cmd_rad[j] < follower::kFr3QMin[jj] || o.q_cmd_rad[j] > follower::kFr3QMax[jj]) {
          out.within_limits = false;
        }
        if (std::abs(o.qd_cmd_rad_s[j]) > follower::kFr3DqMax[jj]) out.velocity_ok = false;
      }
      EXPECT_TRUE(world.robot(a).write(o.q_cmd_rad, o.qd_cmd_rad_s));
    }
    EXPECT_TRUE(world.step(0.001));
    for (int a = 0; a < FollowerWorld::kArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      const FollowerTruth t = world.truth(a);
      out.arm[i].target.push_back(held[i]);
      out.arm[i].tip.push_back(t.p_FI);
      out.arm[i].rcm_m.push_back(t.rcm_deviation_m);
    }
  }
  return out;
}

// Best-aligning pure delay (ms, 0…400) between target and tip over samples after from_s, and the
// mean tip error (m) once that delay is removed.
int fitted_delay_ms(const ArmTrace& tr, double from_s, double& mean_err_m) {
  const auto from = static_cast<std::size_t>(from_s * 1000.0);
  int best = 0;
  double best_sq = 1e300;
  for (int d = 0; d <= 400; ++d) {
    double sq = 0.0;
    for (std::size_t k = from; k < tr.tip.size(); ++k) {
      sq += (tr.tip[k] - tr.target[k - static_cast<std::size_t>(d)]).squaredNorm();
    }
    if (sq < best_sq) {
      best_sq = sq;
      best = d;
    }
  }
  double sum = 0.0;
  for (std::size_t k = from; k < tr.tip.size(); ++k) {
    sum += (tr.tip[k] - tr.target[k - static_cast<std::size_t>(best)]).norm();
  }
  mean_err_m = sum / static_cast<double>(tr.tip.size() - from);
  return best;
}

double p99(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(0.99 * static_cast<double>(v.size() - 1))];
}

// ±3 cm reversing line along n1 (8 s period, ramped in over 2 s), like the bench line.
Vec3 bench_line(const Frame& f, double t) {
  const double ph = std::fmod(t, 8.0) / 8.0;
  const double s = ph < 0.5 ? 4 * ph - 1 : 3 - 4 * ph;
  return f.p0 + 0.03 * std::min(1.0, t / 2.0) * s * f.n1;
}

// 3 cm circle (radius 1.5 cm) through the start tip, 0.2 Hz, ramped in over 1 s.
Vec3 circle_3cm(const Frame& f, double t) {
  const double w = 2 * kPi * 0.2, r = 0.015, ramp = std::min(1.0, t);
  return f.p0 + ramp * r * (std::sin(w * t) * f.n1 + (1 - std::cos(w * t)) * f.n2);
}

TEST(FollowerRcmSim, DefaultResponseLagsLikeThePlatformAndKeepsTheShaftOnThePort) {
  const follower::RcmConfig rcm;  // default: lag τ = 0.204 s + 15 ms dead time
  const FollowerRun r = run_follower(rcm, bench_line, 12.0);
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const ArmTrace& tr = r.arm[static_cast<std::size_t>(a)];
    double mean_err = 0.0;
    const int d = fitted_delay_ms(tr, 4.0, mean_err);
    const double rcm_p99 = p99(std::vector<double>(tr.rcm_m.begin() + 500, tr.rcm_m.end()));
    std::printf("MuJoCo, default response, ±3 cm line, arm %d: fitted lag %d ms, RCM p99 %.3f mm\n",
                a, d, rcm_p99 * 1e3);
    EXPECT_GE(d, 220) << "arm " << a;
    EXPECT_LE(d, 240) << "arm " << a;
    EXPECT_LT(rcm_p99, 0.5e-3) << "arm " << a;
  }
  EXPECT_TRUE(r.within_limits);
  EXPECT_TRUE(r.velocity_ok);
}

TEST(FollowerRcmSim, FastResponseWithoutDelayTracksA3cmCircleWithin0p3mm) {
  follower::RcmConfig rcm;
  rcm.response = follower::Response::kFast;  // no target filter, no dead time
  ASSERT_EQ(rcm.effective_dead_time_s(), 0.0);
  const FollowerRun r = run_follower(rcm, circle_3cm, 7.0);
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const ArmTrace& tr = r.arm[static_cast<std::size_t>(a)];
    double mean_err = 0.0;
    const int d = fitted_delay_ms(tr, 2.0, mean_err);
    const double rcm_p99 = p99(std::vector<double>(tr.rcm_m.begin() + 500, tr.rcm_m.end()));
    double raw = 0.0;
    for (std::size_t k = 2000; k < tr.tip.size(); ++k) raw += (tr.tip[k] - tr.target[k]).norm();
    raw /= static_cast<double>(tr.tip.size() - 2000);
    std::printf(
        "MuJoCo, fast response, 3 cm circle, arm %d: fitted delay %d ms, mean tip error %.3f mm "
        "after removing it (%.3f mm raw), RCM p99 %.3f mm\n",
        a, d, mean_err * 1e3, raw * 1e3, rcm_p99 * 1e3);
    EXPECT_LE(d, 25) << "arm " << a;
    EXPECT_LT(mean_err, 0.3e-3) << "arm " << a;
    EXPECT_LT(rcm_p99, 0.5e-3) << "arm " << a;
  }
  EXPECT_TRUE(r.within_limits);
  EXPECT_TRUE(r.velocity_ok);
}

}  // namespace
}  // namespace openmaster::sim
