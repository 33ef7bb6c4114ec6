#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/config.hpp"
#include "leader/grasp.hpp"

namespace openmaster::leader {
namespace {

constexpr int64_t kMs = 1'000'000;

devices::GraspSample sample(double deg, int64_t t) {
  devices::GraspSample s;
  s.stamp_ns = t;
  s.angle_deg = std::fmod(std::fmod(deg, 360.0) + 360.0, 360.0);
  return s;
}

TEST(GraspNormalizer, ResolutionMatchesPaper) {
  GraspNormalizer g{GraspConfig{}};
  EXPECT_NEAR(g.resolution_percent_per_count(), 0.45, 0.001);  // 1 count = 0.45 % of opening
}

TEST(GraspNormalizer, UnwrapsAcrossTheSeamWithoutAJump) {
  GraspConfig c;
  c.open_deg = 350.0;  // the lever travel straddles the sensor's 0/360 seam
  c.closed_deg = 370.0;
  GraspNormalizer g(c);
  double prev = -1.0;
  double max_step = 0.0;
  int64_t t = 0;
  for (int k = 0; k <= 200; ++k, t += 6 * kMs) {
    const double deg = 350.0 + 20.0 * k / 200.0;  // 350 → 10 (through 0)
    const auto& st = g.update(sample(deg, t), true, t);
    ASSERT_TRUE(st.ok) << deg;
    if (prev >= 0.0) max_step = std::max(max_step, std::abs(st.grasp - prev));
    EXPECT_NEAR(st.grasp, k / 200.0, 1e-9);
    prev = st.grasp;
  }
  EXPECT_LT(max_step, 0.006);
  EXPECT_NEAR(prev, 1.0, 1e-9);
  // And back.
  for (int k = 200; k >= 0; --k, t += 6 * kMs) {
    const auto& st = g.update(sample(350.0 + 20.0 * k / 200.0, t), true, t);
    EXPECT_NEAR(st.grasp, k / 200.0, 1e-9);
  }
}

TEST(GraspNormalizer, FirstSampleOnTheBranchOfTheCalibration) {
  GraspConfig c;
  c.open_deg = 350.0;
  c.closed_deg = 370.0;
  GraspNormalizer g(c);
  // First sample reads 5° (just past the seam): that is 365° on the calibrated branch.
  const auto& st = g.update(sample(5.0, 0), true, 0);
  EXPECT_TRUE(st.ok);
  EXPECT_NEAR(st.angle_deg, 365.0, 1e-12);
  EXPECT_NEAR(st.grasp, 0.75, 1e-12);
}

TEST(GraspNormalizer, SignAndClamp) {
  GraspConfig c;
  c.sign = -1.0;
  c.open_deg = -100.0;
  c.closed_deg = -80.0;
  GraspNormalizer g(c);
  EXPECT_NEAR(g.update(sample(90.0, 0), true, 0).grasp, 0.5, 1e-12);
  EXPECT_NEAR(g.update(sample(78.0, kMs), true, kMs).grasp, 1.0, 1e-12);  // past closed
  EXPECT_TRUE(g.status().ok);
  EXPECT_NEAR(g.update(sample(103.0, 2 * kMs), true, 2 * kMs).grasp, 0.0, 1e-12);
}

TEST(GraspNormalizer, BadOrStaleInputClearsOkAndKeepsLastValue) {
  GraspNormalizer g{GraspConfig{}};
  EXPECT_FALSE(g.update(devices::GraspSample{}, false, 0).ok);
  EXPECT_EQ(g.status().fault, GraspFault::kNoSample);
  (void)g.update(sample(9.765, 0), true, 0);
  ASSERT_TRUE(g.status().ok);
  const double held = g.status().grasp;
  EXPECT_NEAR(held, 0.5, 1e-3);
  // Same sample, 40 ms later: stale (window 30 ms).
  const auto& st = g.update(sample(9.765, 0), true, 40 * kMs);
  EXPECT_FALSE(st.ok);
  EXPECT_EQ(st.fault, GraspFault::kStale);
  EXPECT_EQ(st.grasp, held);
  // NaN.
  auto bad = sample(1.0, 41 * kMs);
  bad.angle_deg = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(g.update(bad, true, 41 * kMs).fault, GraspFault::kNonFinite);
  // Magnet slipped: far outside the calibrated travel.
  EXPECT_EQ(g.update(sample(80.0, 42 * kMs), true, 42 * kMs).fault, GraspFault::kOutOfRange);
  EXPECT_EQ(g.status().grasp, held);
  // Recovers.
  EXPECT_TRUE(g.update(sample(19.0, 43 * kMs), true, 43 * kMs).ok);
}

TEST(GraspNormalizer, RejectsBadCalibration) {
  GraspConfig c;
  c.closed_deg = c.open_deg;
  EXPECT_THROW(GraspNormalizer{c}, core::ConfigError);
}

TEST(ClutchDebouncer, IgnoresBouncesAndEngagesAfterDebounce) {
  ClutchConfig c;  // 30 ms
  ClutchDebouncer d(c);
  int64_t t = 0;
  EXPECT_FALSE(d.update(t, t).engaged);
  // Contact bounce on press: 3 edges within 8 ms, then held.
  d.push({100 * kMs, true});
  d.push({103 * kMs, false});
  d.push({108 * kMs, true});
  int64_t engaged_at = -1;
  for (t = 100 * kMs; t < 200 * kMs; t += 5 * kMs) {
    if (d.update(t, t).engaged && engaged_at < 0) engaged_at = t;
  }
  EXPECT_EQ(engaged_at, 140 * kMs);  // 108 + 30 → first cycle at or after 138 ms
  EXPECT_EQ(d.status().transitions, 1U);
  // A 10-ms release glitch does not disengage.
  d.push({200 * kMs, false});
  d.push({210 * kMs, true});
  for (t = 200 * kMs; t < 300 * kMs; t += 5 * kMs) EXPECT_TRUE(d.update(t, t).engaged);
  // A real release does.
  d.push({300 * kMs, false});
  for (t = 300 * kMs; t < 400 * kMs; t += 5 * kMs) (void)d.update(t, t);
  EXPECT_FALSE(d.status().engaged);
  EXPECT_EQ(d.status().transitions, 2U);
}

TEST(ClutchDebouncer, StalePedalReleasesAndNeedsARelease) {
  ClutchConfig c;
  ClutchDebouncer d(c);
  d.push({0, true});
  int64_t t = 0;
  for (; t <= 100 * kMs; t += 5 * kMs) (void)d.update(t, t);
  ASSERT_TRUE(d.status().engaged);
  // Pedal goes silent (alive stamp frozen at 100 ms): stale after 0.5 s → released.
  const int64_t alive = 100 * kMs;
  for (; t <= 700 * kMs; t += 5 * kMs) (void)d.update(t, alive);
  EXPECT_FALSE(d.status().engaged);
  EXPECT_FALSE(d.status().ok);
  EXPECT_EQ(d.status().fault, ClutchFault::kStale);
  // Heard again with the pedal still pressed: stays released until released once.
  for (; t <= 800 * kMs; t += 5 * kMs) (void)d.update(t, t);
  EXPECT_FALSE(d.status().engaged);
  EXPECT_TRUE(d.status().ok);
  EXPECT_EQ(d.status().fault, ClutchFault::kAwaitRelease);
  d.push({t, false});
  for (int k = 0; k < 10; ++k, t += 5 * kMs) (void)d.update(t, t);
  d.push({t, true});
  for (int k = 0; k < 10; ++k, t += 5 * kMs) (void)d.update(t, t);
  EXPECT_TRUE(d.status().engaged);
  EXPECT_EQ(d.status().fault, ClutchFault::kNone);
}

TEST(ClutchDebouncer, PressedMayMeanReleased) {
  ClutchConfig c;
  c.pressed_engages = false;
  ClutchDebouncer d(c);
  for (int64_t t = 0; t < 100 * kMs; t += 5 * kMs) (void)d.update(t, t);
  EXPECT_TRUE(d.status().engaged);
  d.push({100 * kMs, true});
  for (int64_t t = 100 * kMs; t < 200 * kMs; t += 5 * kMs) (void)d.update(t, t);
  EXPECT_FALSE(d.status().engaged);
}

}  // namespace
}  // namespace openmaster::leader
