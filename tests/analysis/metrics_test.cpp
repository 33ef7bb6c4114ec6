#include <gtest/gtest.h>

#include <cmath>

#include "analysis/metrics.hpp"

namespace openmaster::analysis {
namespace {

constexpr int64_t kStep = 5'000'000;  // 200 Hz

// A hand that is engaged except during [release_from, release_to) samples, moving +x at 1 cm/s
// while engaged and being re-centred by `recentre` m (−x) while released.
HandData synthetic_hand(int samples, int release_from, int release_to, double recentre) {
  HandData h;
  h.side = "right";
  double x = 0.0;
  for (int i = 0; i < samples; ++i) {
    const bool engaged = i < release_from || i >= release_to;
    if (i > 0) x += engaged ? 0.01 * 0.005 : -recentre / (release_to - release_from);
    auto& m = h.master;
    m.t_ns.push_back(i * kStep);
    m.publish_ns.push_back(i * kStep + 100'000);
    m.seq.push_back(static_cast<uint32_t>(i));
    m.p_W_m.emplace_back(x, 0.0, 0.0);
    m.q_W.push_back(
        Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * i * 0.005, Eigen::Vector3d::UnitZ())));
    m.grasp.push_back(0.5 + 0.4 * std::sin(2 * 3.14159265358979 * 0.5 * i * 0.005));  // 0.5 Hz
    m.engaged.push_back(engaged ? 1 : 0);
    m.flags.push_back(0x0F);
  }
  return h;
}

TEST(Clutch, RepositioningJumpAndPedalLatency) {
  HandData h = synthetic_hand(2000, 800, 1000, 0.10);
  // Follower: tip still during release, target tracks it; the target after re-engagement
  // continues from the measured tip.
  for (int i = 0; i < 2000; ++i) {
    const int64_t t = i * kStep;
    const double x = i < 800 ? i * 1e-5 : (i < 1000 ? 799e-5 : 799e-5 + (i - 1000) * 1e-5);
    h.follower.tip_F.push(t, Eigen::Vector3d(x, 0, 0.1));
    h.follower.adapter_state.push_back(i >= 800 && i < 1000 ? 1 : 2);
    h.target.t_ns.push_back(t);
    h.target.source_stamp_ns.push_back(i * kStep);
    h.target.source_seq.push_back(static_cast<uint32_t>(i));
    h.target.hold.push_back(0);
    h.target.tip_F.push(t, Eigen::Vector3d(x + (i == 1000 ? 3e-6 : 0.0), 0, 0.1));
  }
  h.pedal.t_ns = {800 * kStep - 3'000'000, 1000 * kStep - 7'000'000};
  h.pedal.pressed = {1, 0};
  const auto events = clutch_releases(h);
  ASSERT_EQ(events.size(), 1U);
  const ReleaseEvent& e = events[0];
  EXPECT_FALSE(e.excluded);
  // From the first released sample to the first engaged one: 199 released steps of 0.5 mm and
  // one engaged step of 50 µm.
  EXPECT_NEAR(e.hand_repositioning_m, 0.1 - 0.0005 - 0.00005, 1e-9);
  EXPECT_NEAR(e.instrument_motion_release_m, 0.0, 1e-12);
  EXPECT_NEAR(e.reengage_jump_m, 3e-6, 1e-12);
  EXPECT_NEAR(e.pedal_latency_s, 0.007, 1e-9);
  // 0.5 s after engagement the tip has moved 100 samples × 10 µm.
  EXPECT_NEAR(e.instrument_motion_after_m, 1e-3, 1e-9);
}

TEST(Clutch, ReleaseCutByFaultOrEndIsExcluded) {
  HandData h = synthetic_hand(1000, 300, 400, 0.05);
  for (int i = 0; i < 1000; ++i) {
    h.follower.tip_F.push(i * kStep, Eigen::Vector3d::Zero());
    h.follower.adapter_state.push_back(i == 350 ? 3 : 2);
    h.target.t_ns.push_back(i * kStep);
    h.target.source_stamp_ns.push_back(i * kStep);
    h.target.source_seq.push_back(static_cast<uint32_t>(i));
    h.target.hold.push_back(0);
    h.target.tip_F.push(i * kStep, Eigen::Vector3d::Zero());
  }
  auto events = clutch_releases(h);
  ASSERT_EQ(events.size(), 1U);
  EXPECT_TRUE(events[0].excluded);
  HandData open_end = synthetic_hand(1000, 900, 1000, 0.05);
  events = clutch_releases(open_end);
  ASSERT_EQ(events.size(), 1U);
  EXPECT_TRUE(events[0].excluded);
}

TEST(Timing, GapsAndSequenceAccounting) {
  std::vector<int64_t> t;
  std::vector<uint32_t> seq;
  for (uint32_t i = 0; i < 100; ++i) {
    if (i == 40) continue;                                                     // lost
    t.push_back(static_cast<int64_t>(i) * kStep + (i > 60 ? 30'000'000 : 0));  // one 35 ms gap
    seq.push_back(i);
  }
  seq.push_back(70);  // duplicate
  t.push_back(t.back() + kStep);
  std::swap(seq[10], seq[11]);  // reorder
  const StreamTiming s = stream_timing(t, &seq);
  EXPECT_EQ(s.expected, 100U);
  EXPECT_EQ(s.lost, 1U);
  EXPECT_EQ(s.duplicated, 1U);
  EXPECT_EQ(s.reordered, 1U);
  EXPECT_EQ(s.gaps_over_20ms, 1U);
  EXPECT_NEAR(s.largest_gap_s, 0.035, 1e-12);
}

TEST(Timing, DeadTimeFromPublicationToTarget) {
  HandData h = synthetic_hand(100, 1000, 1000, 0.0);
  for (int i = 0; i < 100; ++i) {
    h.target.t_ns.push_back(i * kStep + 100'000 + 1'500'000);
    h.target.source_seq.push_back(static_cast<uint32_t>(i));
    h.target.source_stamp_ns.push_back(i * kStep);
    h.target.hold.push_back(0);
    h.target.tip_F.push(i * kStep, Eigen::Vector3d::Zero());
  }
  const auto d = dead_times_s(h);
  ASSERT_EQ(d.size(), 100U);
  for (double v : d) EXPECT_NEAR(v, 0.0015, 1e-12);
}

TEST(Wrist, DutyLossTemperatureAndProtection) {
  WristSeries w;
  for (int i = 0; i < 100; ++i) {
    w.t_ns.push_back(i * kStep);
    const double c = i < 11 ? 0.8 : 0.0;  // 11 % duty
    w.current_a.emplace_back(c, 0.0);
    w.copper_loss_w.emplace_back(c * c * 2.0, 0.0);
    w.temperature_c.emplace_back(36.0 + 0.01 * i, 35.0);
    w.protection.push_back(i >= 50 && i < 60 ? 2 : 0);
  }
  const WristSummary s = wrist_summary(w);
  EXPECT_NEAR(s.duty, 0.11, 1e-12);
  EXPECT_NEAR(s.copper_loss_w, 0.11 * 1.28, 1e-12);
  EXPECT_NEAR(s.max_temp_c, 36.99, 1e-12);
  EXPECT_EQ(s.protection_events, 1U);
}

TEST(OperatorMetrics, IndependentComputation) {
  // 60 s session with 3 releases of 1 s, each re-centring 8 cm.
  HandData h;
  double x = 0;
  int release = 0;
  for (int i = 0; i < 12000; ++i) {
    const int phase = i % 4000;
    const bool engaged = phase < 3800;
    if (!engaged && phase == 3800) ++release;
    if (i > 0) x += engaged ? 0.02 * 0.005 : -0.08 / 200.0;
    auto& m = h.master;
    m.t_ns.push_back(i * kStep);
    m.seq.push_back(static_cast<uint32_t>(i));
    m.p_W_m.emplace_back(x, 0, 0);
    m.q_W.push_back(
        Eigen::Quaterniond(Eigen::AngleAxisd(1.0 * i * 0.005, Eigen::Vector3d::UnitX())));
    // Grip: a triangle wave 0.2 → 0.8 → 0.2 with period 2 s while engaged: 2 movements per period.
    const double tp = std::fmod(i * 0.005, 2.0);
    m.grasp.push_back(tp < 1.0 ? 0.2 + 0.6 * tp : 0.8 - 0.6 * (tp - 1.0));
    m.engaged.push_back(engaged ? 1 : 0);
    m.flags.push_back(0x0F);
  }
  const OperatorMetrics r = operator_metrics(h);
  EXPECT_EQ(r.releases, 3U);
  EXPECT_NEAR(r.console_time_s, 59.995, 1e-9);
  EXPECT_NEAR(r.clutch_releases_per_min, 3.0 / (59.995 / 60.0), 1e-9);
  EXPECT_NEAR(r.hand_recentring_m, 0.08, 1e-3);
  EXPECT_NEAR(r.manipulating_share, 57.0 / 59.995, 2e-3);
  // Engaged 57 s of a 2-s triangle wave: ≈ 57 movements (one per half period) minus edge effects.
  EXPECT_NEAR(r.grip_movements_per_engaged_min, 57.0, 4.0);
  EXPECT_NEAR(r.handle_angular_speed_rad_s, 1.0, 1e-6);
  // Hand speed while engaged is 2 cm/s; tip speed is a third of it.
  const auto q = quantiles(r.hand_speed_m_s, {0.5});
  EXPECT_NEAR(q[0], 0.02, 1e-6);
  EXPECT_NEAR(quantiles(r.tip_speed_m_s, {0.5})[0], 0.02 / 3.0, 1e-6);
}

TEST(Normalisation, MedianAndIqr) {
  const ReferenceStats ref = reference_stats({1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(ref.median, 3);
  EXPECT_DOUBLE_EQ(ref.q1, 2);
  EXPECT_DOUBLE_EQ(ref.q3, 4);
  EXPECT_DOUBLE_EQ(normalise(4.0, ref), 0.5);
  EXPECT_DOUBLE_EQ(normalise(4.0, reference_stats({2, 2, 2})), 0.0);  // IQR 0 guarded
}

}  // namespace
}  // namespace openmaster::analysis
