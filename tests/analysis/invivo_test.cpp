// The in-vivo analysis (analysis/invivo.hpp) on hands built here with known events: a follower
// stall, releases with known instrument drift, engagements with known roll use, grip movements at
// known times; and the same figures in summary.json and the report.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "analysis/invivo.hpp"
#include "analysis/report.hpp"

namespace openmaster::analysis {
namespace {

constexpr int64_t kMs = 1'000'000;

// 20 s at 200 Hz (master, target) and 1 kHz (follower, = target 10 ms late), engaged except
// [5, 6), [11, 12) and [15, 16) s. The target moves on a 30-mm circle at 1 rad/s while engaged
// and holds while released; the roll ramps 40° over the first engagement, 10° over the second.
HandData synthetic_hand() {
  HandData h;
  h.side = "right";
  auto engaged_at = [](int64_t t) {
    const double s = static_cast<double>(t) * 1e-9;
    return !((s >= 5 && s < 6) || (s >= 11 && s < 12) || (s >= 15 && s < 16));
  };
  // The target's path: time spent engaged drives the circle (it holds while released).
  auto engaged_time = [&](int64_t t) {
    double e = 0;
    for (int64_t u = 0; u < t; u += 5 * kMs) e += engaged_at(u) ? 0.005 : 0.0;
    return e;
  };
  auto target_at = [&](int64_t t) {
    const double a = engaged_time(t);
    return Eigen::Vector3d(0.03 * std::cos(a), 0.03 * std::sin(a), 0.1);
  };
  for (int64_t t = 0; t <= 20'000 * kMs; t += 5 * kMs) {
    const bool on = engaged_at(t);
    h.master.t_ns.push_back(t);
    h.master.publish_ns.push_back(t);
    h.master.seq.push_back(static_cast<uint32_t>(h.master.t_ns.size()));
    // The hand: re-centres by 20 mm in each release.
    const double s = static_cast<double>(t) * 1e-9;
    const double shift = 0.02 * ((s >= 6) + (s >= 12) + (s >= 16));
    h.master.p_W_m.push_back(target_at(t) * 3.0 + Eigen::Vector3d(shift, 0, 0));
    h.master.q_W.push_back(Eigen::Quaterniond::Identity());
    // Grip: closes at 2.0 s, opens at 3.0 s (two movements), closes at 8.5 s (one).
    h.master.grasp.push_back((s >= 2.0 && s < 3.0) || s >= 8.5 ? 0.9 : 0.1);
    h.master.engaged.push_back(on ? 1 : 0);
    h.master.flags.push_back(0x0F);
    h.target.t_ns.push_back(t);
    h.target.source_stamp_ns.push_back(t);
    h.target.source_seq.push_back(h.master.seq.back());
    h.target.hold.push_back(on ? 0 : 1);
    h.target.tip_F.push(t, target_at(t));
    const double roll = s < 5 ? 0.7 * s / 5 : (s < 11 ? 0.7 + 0.175 * (s - 6) / 5 : 0.875);
    h.target.roll_rad.push_back(roll);
  }
  for (int64_t t = 0; t <= 20'000 * kMs; t += kMs) {
    // The follower 10 ms behind the target; frozen from 8.0 to 8.6 s (a stall). While released
    // it drifts: 0.5 mm in the first release, 2 mm in the second, none in the third.
    int64_t tt = std::max<int64_t>(0, t - 10 * kMs);
    if (t >= 8'000 * kMs && t < 8'600 * kMs) tt = 8'000 * kMs - 10 * kMs;
    Eigen::Vector3d p = target_at(tt);
    const double s = static_cast<double>(t) * 1e-9;
    if (s >= 5 && s < 6) p.z() += 0.0005 * (s - 5);
    if (s >= 11 && s < 12) p.z() += 0.002 * (s - 11);
    h.follower.tip_F.push(t, p);
    h.follower.roll_rad.push_back(0.0);
    h.follower.rcm_deviation_m.push_back(0.0);
    h.follower.adapter_state.push_back(2);
    h.follower.reason.push_back(0);
  }
  return h;
}

Trajectory engaged_targets(const TargetSeries& tg) {
  Trajectory tr;
  for (std::size_t i = 0; i < tg.t_ns.size(); ++i) {
    if (tg.hold[i] == 0) tr.push(tg.t_ns[i], tg.tip_F.p_m[i]);
  }
  return tr;
}

TEST(InVivo, AStalledFollowerIsFoundReportedAndLeftOutOfTheTracking) {
  const HandData h = synthetic_hand();
  const auto stalls = detect_stalls(h);
  ASSERT_EQ(stalls.size(), 1u);
  EXPECT_NEAR(static_cast<double>(stalls[0].t_begin_ns) * 1e-9, 8.0, 0.006);  // 5-ms target steps
  EXPECT_NEAR(static_cast<double>(stalls[0].t_end_ns) * 1e-9, 8.6, 0.002);
  EXPECT_GT(stalls[0].target_motion_m, 0.015);  // 0.6 s at 30 mm/s
  // The follower held still in the releases too, but the target held with it: not a stall.
  const HandAnalysis a = analyze_hand(h);
  EXPECT_EQ(a.in_vivo.stalls.size(), 1u);
  // Tracking without the stall: the 10-ms delay found, the aligned error tiny; with it, the
  // stall's error would dominate the maximum.
  EXPECT_NEAR(a.tracking.delay_s, 0.010, 0.002);
  EXPECT_LT(a.tracking.aligned.max, 0.0005);
  const TrackingResult with_stall = analyze_tracking(engaged_targets(h.target), h.follower.tip_F);
  EXPECT_GT(with_stall.aligned.max, 0.01);
}

TEST(InVivo, ReanchoringRollUseGraspStabilityAndTheRepresentativeReleaseAreTheBuiltOnes) {
  const HandData h = synthetic_hand();
  const HandAnalysis a = analyze_hand(h);
  const InVivo& v = a.in_vivo;
  // Three releases; the instrument drifted 0.5, 2 and 0 mm (plus 0.3 mm of its 10-ms lag behind
  // the 30-mm/s target): two under 1 mm.
  ASSERT_EQ(a.releases.size(), 3u);
  EXPECT_EQ(v.valid_releases, 3u);
  EXPECT_EQ(v.reanchored_under_1mm, 2u);
  // The representative release: median hand repositioning (all 20 mm here: the middle one), its
  // trace from 0.5 s before to 0.5 s after, the hand's displacement reaching 20 mm.
  EXPECT_EQ(v.representative.release, 1);
  EXPECT_NEAR(v.representative.engage_s, 1.0, 0.01);
  ASSERT_FALSE(v.representative.t_s.empty());
  EXPECT_NEAR(v.representative.t_s.front(), -0.5, 0.01);
  EXPECT_NEAR(v.representative.t_s.back(), 1.5, 0.01);
  // At re-engagement the hand is 20 mm from where it let go (the target held meanwhile).
  for (std::size_t i = 0; i < v.representative.t_s.size(); ++i) {
    if (std::abs(v.representative.t_s[i] - 1.0) < 0.003) {
      EXPECT_NEAR(v.representative.hand_mm[i], 20.0, 0.5);
    }
  }
  // Roll: 40° over the first engagement, 10° over the second, none later.
  ASSERT_EQ(v.roll.size(), 4u);
  EXPECT_NEAR(v.roll[0].range_deg, 40.1, 0.2);
  EXPECT_NEAR(v.roll[1].range_deg, 10.0, 0.2);
  EXPECT_NEAR(v.roll[2].range_deg, 0.0, 1e-9);
  EXPECT_NEAR(v.roll[0].active_share, 1.0, 0.01);  // 8 °/s, above 5 °/s throughout
  EXPECT_NEAR(v.roll[1].active_share, 0.0, 0.01);  // 2 °/s
  // Grasp: movements at 2.0, 3.0 and 8.5 s; of the 20 1-s windows [k, k+1), 17 are wholly
  // engaged; those holding a movement: [2,3), [3,4), [8,9) → 14 stable.
  EXPECT_EQ(v.grasp_windows, 17u);
  EXPECT_EQ(v.grasp_stable_windows, 14u);
  // Residual against tip speed: the follower is the target 40 ms late, so every bin's residual
  // is tiny once aligned; the circle's 30 mm/s (hand speed ÷ 3… the target's own) lands in 20–40.
  ASSERT_FALSE(v.residual_by_speed.empty());
  std::size_t n = 0;
  for (const auto& b : v.residual_by_speed) {
    n += b.residual_m.count;
    EXPECT_LT(b.residual_m.p95, 0.0005) << b.lo_mm_s;
  }
  bool in_20_40 = false;
  for (const auto& b : v.residual_by_speed)
    in_20_40 = in_20_40 || (b.lo_mm_s == 20 && b.residual_m.count > 1000);
  EXPECT_TRUE(in_20_40);
  EXPECT_EQ(n, a.tracking.aligned.count);

  // summary.json and the report carry them.
  SessionData data;
  data.hands.push_back(h);
  const SessionAnalysis s = analyze_session(data);
  const nlohmann::json doc = to_json(s);
  const auto& j = doc["right"]["in_vivo"];
  EXPECT_EQ(j["stalls"]["count"], 1);
  EXPECT_EQ(j["reanchoring"]["valid_releases"], 3);
  EXPECT_EQ(j["reanchoring"]["drift_under_1mm"], 2);
  EXPECT_EQ(j["grasp_stability"]["stable"], 14);
  EXPECT_EQ(j["roll_use"]["engagements"], 4);
  EXPECT_EQ(j["representative_release"]["index"], 1);
  EXPECT_FALSE(j["residual_vs_tip_speed"].empty());
  EXPECT_EQ(doc["in_vivo_both_hands"]["reanchoring"]["drift_under_1mm"], 2);
  const std::string html = render_html(s, data, "in vivo");
  for (const char* panel :
       {"Representative release (right): 2 of 3 valid releases drifted",
        "Tracking residual against commanded tip speed (right)", "Roll use per engagement (right)",
        "Grasp stability (right)", "tip stalled for 0.60 s"}) {
    EXPECT_NE(html.find(panel), std::string::npos) << panel;
  }
}

}  // namespace
}  // namespace openmaster::analysis
