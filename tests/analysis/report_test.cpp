#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "analysis/report.hpp"

namespace openmaster::analysis {
namespace {

// A small session: one hand, circle motion with a follower lagging 230 ms, two releases, wrist.
SessionData synthetic_session(bool with_follower) {
  SessionData data;
  HandData h;
  h.side = "right";
  const int64_t step = 5'000'000;
  const double lag = 0.23;
  for (int i = 0; i < 200 * 30; ++i) {
    const double t = i * 0.005;
    const bool engaged = !((i > 1000 && i < 1200) || (i > 3000 && i < 3300));
    h.master.t_ns.push_back(i * step);
    h.master.publish_ns.push_back(i * step + 50'000);
    h.master.seq.push_back(static_cast<uint32_t>(i));
    h.master.p_W_m.emplace_back(0.05 * std::cos(t), 0.05 * std::sin(t), 0.3);
    h.master.q_W.push_back(
        Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * t, Eigen::Vector3d::UnitZ())));
    h.master.grasp.push_back(0.5 + 0.3 * std::sin(t));
    h.master.engaged.push_back(engaged ? 1 : 0);
    h.master.flags.push_back(0x0F);
    if (with_follower) {
      const Eigen::Vector3d target(0.02 * std::cos(t), 0.02 * std::sin(t), 0.1);
      h.target.t_ns.push_back(i * step + 1'000'000);
      h.target.source_stamp_ns.push_back(i * step);
      h.target.source_seq.push_back(static_cast<uint32_t>(i));
      h.target.hold.push_back(0);
      h.target.tip_F.push(i * step + 1'000'000, target);
      h.target.roll_rad.push_back(0.3 * std::sin(t));
      const double tm = t - lag;
      h.follower.tip_F.push(i * step,
                            Eigen::Vector3d(0.02 * std::cos(tm), 0.02 * std::sin(tm), 0.1));
      h.follower.roll_rad.push_back(0.3 * std::sin(tm));
      h.follower.rcm_deviation_m.push_back(1e-4);
      h.follower.adapter_state.push_back(engaged ? 2 : 1);
      h.follower.reason.push_back(0);
    }
    h.wrist.t_ns.push_back(i * step);
    h.wrist.current_a.emplace_back(i % 10 == 0 ? 0.5 : 0.0, 0.0);
    h.wrist.temperature_c.emplace_back(35.0 + i * 1e-4, 35.0);
    h.wrist.copper_loss_w.emplace_back(0.1, 0.0);
    h.wrist.protection.push_back(0);
  }
  h.segments.push_back({"circle", 0, 30'000'000'000LL});
  data.hands.push_back(h);
  return data;
}

TEST(Report, SummaryJsonHasTheDocumentedFields) {
  const SessionData data = synthetic_session(true);
  const SessionAnalysis a = analyze_session(data);
  const nlohmann::json j = to_json(a);
  ASSERT_TRUE(j.contains("right"));
  const auto& r = j["right"];
  EXPECT_NEAR(r["delay_ms"].get<double>(), 229.0,
              2.0);  // 230 ms lag minus the 1 ms target stamp offset
  EXPECT_LT(r["tip_error_mm"]["aligned_mean"].get<double>(), 0.05);
  EXPECT_GT(r["tip_error_mm"]["raw_mean"].get<double>(), 1.0);
  EXPECT_EQ(r["clutch"]["releases"].get<int>(), 2);
  EXPECT_NEAR(r["wrist"]["duty"].get<double>(), 0.1, 1e-9);
  EXPECT_NEAR(r["rcm_deviation_mm"]["p99"].get<double>(), 0.1, 1e-9);
  EXPECT_NEAR(r["dead_time_ms"]["median"].get<double>(), 0.95, 1e-9);
  EXPECT_TRUE(r["segments_mm"].contains("circle"));
  EXPECT_NEAR(r["roll_error_deg"]["delay_ms"].get<double>(), 229.0, 3.0);
}

TEST(Report, HtmlIsSelfContainedAndEveryPlotHasContent) {
  const SessionData data = synthetic_session(true);
  const SessionAnalysis a = analyze_session(data);
  const std::string html = render_html(a, data, "test session");
  EXPECT_EQ(html.find("<script"), std::string::npos);  // no scripts, no external resources
  EXPECT_EQ(html.find("http://"), html.find("http://www.w3.org/2000/svg"));
  const std::string key = "data-drawn=\"";
  int plots = 0;
  for (auto pos = html.find(key); pos != std::string::npos; pos = html.find(key, pos + 1)) {
    ++plots;
    EXPECT_GT(std::stoi(html.substr(pos + key.size())), 0) << "an empty plot";
  }
  EXPECT_GE(plots, 6);
}

TEST(Report, MissingFollowerChannelsAreSkippedAndSaid) {
  const SessionData data = synthetic_session(false);
  const SessionAnalysis a = analyze_session(data);
  const nlohmann::json j = to_json(a);
  EXPECT_FALSE(j["right"]["has_follower"].get<bool>());
  EXPECT_FALSE(j["right"].contains("tip_error_mm"));
  const std::string html = render_html(a, data, "no follower");
  EXPECT_NE(html.find("No follower channels"), std::string::npos);
}

TEST(Report, ReferenceNormalisation) {
  const SessionData data = synthetic_session(true);
  const SessionAnalysis a = analyze_session(data);
  std::vector<SessionAnalysis> refs = {a, a, a};
  const ReferenceComparison cmp = compare_to_reference(a, refs);
  ASSERT_EQ(cmp.metrics.size(), 5U);
  for (const auto& m : cmp.metrics) EXPECT_DOUBLE_EQ(m.z, 0.0);  // identical references: IQR 0 → 0
  const std::string html = render_html(a, data, "with reference", &cmp);
  EXPECT_NE(html.find("Normalised metrics"), std::string::npos);
}

}  // namespace
}  // namespace openmaster::analysis
