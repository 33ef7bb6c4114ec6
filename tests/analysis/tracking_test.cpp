#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "analysis/tracking.hpp"

namespace openmaster::analysis {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d circle(double t, double radius, double omega) {
  return {radius * std::cos(omega * t), radius * std::sin(omega * t), 0.1};
}

TEST(ErrorStats, HandComputed) {
  const ErrorStats s = error_stats({4.0, 1.0, 3.0, 2.0, 5.0});
  EXPECT_EQ(s.count, 5U);
  EXPECT_DOUBLE_EQ(s.mean, 3.0);
  EXPECT_DOUBLE_EQ(s.median, 3.0);
  EXPECT_DOUBLE_EQ(s.p95, 4.8);  // linear interpolation between 4 and 5 at 0.95·4 = 3.8
  EXPECT_DOUBLE_EQ(s.max, 5.0);
  EXPECT_EQ(error_stats({}).count, 0U);
}

// sort_values gives std::sort's order, bit for bit, on the series analysis sorts (errors and
// speeds: non-negative, many equal, one magnitude or several) and on signed values, across the
// size where it changes method.
TEST(SortValues, GivesTheOrderOfStdSort) {
  std::mt19937_64 rng(7);
  std::lognormal_distribution<double> magnitude(-7.0, 2.0);
  std::uniform_int_distribution<int> pick(0, 9);
  for (std::size_t n : {0, 1, 2, 1023, 1024, 1025, 5000, 200000}) {
    for (int kind = 0; kind < 3; ++kind) {
      std::vector<double> v(n);
      for (double& x : v) {
        x = magnitude(rng);
        if (kind == 1) x = std::round(x * 1e4) * 1e-4;  // many equal values, some exactly 0
        if (kind == 2 && pick(rng) < 5) x = -x;         // signed
        if (kind == 2 && pick(rng) == 0) x = 0.0;
      }
      std::vector<double> want = v;
      std::sort(want.begin(), want.end());
      sort_values(v);
      ASSERT_EQ(v.size(), want.size());
      for (std::size_t i = 0; i < n; ++i) {
        ASSERT_EQ(std::bit_cast<uint64_t>(v[i]), std::bit_cast<uint64_t>(want[i]))
            << "n " << n << " kind " << kind << " at " << i << ": " << v[i] << " vs " << want[i];
      }
    }
  }
  // The one order std::sort leaves open: −0 and +0 compare equal; sort_values puts −0 first.
  std::vector<double> zeros(2000, 0.0);
  for (std::size_t i = 0; i < zeros.size(); i += 2) zeros[i] = -0.0;
  sort_values(zeros);
  EXPECT_TRUE(std::signbit(zeros.front()));
  EXPECT_FALSE(std::signbit(zeros.back()));
  EXPECT_TRUE(std::is_sorted(zeros.begin(), zeros.end()));
}

TEST(Tracking, RecoversAPureDelayAtSubSampleResolution) {
  // Commanded at 200 Hz, measured at 1 kHz = commanded 231.7 ms earlier (+ 20 µm noise).
  const double delay = 0.2317;
  const double omega = 2 * kPi / 8.0;  // 8 s period, 1.5 cm radius → ~12 mm/s
  Trajectory cmd, meas;
  for (int i = 0; i <= 200 * 40; ++i) {
    const double t = i / 200.0;
    cmd.push(static_cast<int64_t>(std::llround(t * 1e9)), circle(t, 0.015, omega));
  }
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 20e-6);
  for (int i = 0; i <= 1000 * 40; ++i) {
    const double t = i / 1000.0;
    Eigen::Vector3d p = circle(t - delay, 0.015, omega);
    p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    meas.push(static_cast<int64_t>(std::llround(t * 1e9)), p);
  }
  const TrackingResult r = analyze_tracking(cmd, meas);
  EXPECT_NEAR(r.delay_s, delay, 0.5e-3);
  EXPECT_LT(r.aligned.mean, 60e-6);  // ≈ noise (and 5 ms interpolation)
  EXPECT_NEAR(r.raw.mean, 2 * 0.015 * std::sin(omega * delay / 2), 1e-4);  // chord of the lag
}

TEST(Tracking, FirstOrderLagGivesItsPhaseDelay) {
  // measured = first-order lag (τ) of the commanded circle; the best-aligning delay of a
  // sinusoid through G = 1/(τs+1) is atan(ωτ)/ω (an independent, analytic reference).
  const double tau = 0.204;
  const double omega = 2 * kPi / 10.0;
  Trajectory cmd, meas;
  const double dt = 0.001;
  // Start the filter on its steady-state orbit so there is no transient.
  const double gain = 1.0 / std::sqrt(1 + omega * omega * tau * tau);
  const double phase = std::atan(omega * tau);
  Eigen::Vector3d y = gain * circle(-phase / omega, 0.02, omega);
  y.z() = 0.1;
  const double a = 1.0 - std::exp(-dt / tau);
  for (int i = 0; i <= 40000; ++i) {
    const double t = i * dt;
    const Eigen::Vector3d u = circle(t, 0.02, omega);
    cmd.push(static_cast<int64_t>(std::llround(t * 1e9)), u);
    meas.push(static_cast<int64_t>(std::llround(t * 1e9)), y);
    y += a * (u - y);
  }
  const TrackingResult r = analyze_tracking(cmd, meas);
  const double expected = phase / omega;
  EXPECT_NEAR(r.delay_s, expected, 2e-3) << "expected " << expected;
  // After alignment only the amplitude loss remains: radius·(1 − gain).
  EXPECT_NEAR(r.aligned.mean, 0.02 * (1 - gain), 2e-4);
}

TEST(Tracking, SlowSamplesAreExcluded) {
  // A still target: no sample moves faster than 2 mm/s, so nothing is evaluated.
  Trajectory cmd, meas;
  for (int i = 0; i < 1000; ++i) {
    cmd.push(i * 5'000'000LL, Eigen::Vector3d(0, 0, 0.1));
    meas.push(i * 5'000'000LL, Eigen::Vector3d(0.001, 0, 0.1));
  }
  const TrackingResult r = analyze_tracking(cmd, meas);
  EXPECT_EQ(r.raw.count, 0U);
  EXPECT_EQ(r.aligned.count, 0U);
}

}  // namespace
}  // namespace openmaster::analysis
