// `openmaster sim` end to end: the summary has the documented fields with sane values, the same
// seed gives bit-identical recorded payloads, `analyze` of the recording agrees with the
// configured follower lag, and its report.html renders in headless Chromium with every plot drawn.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "app_test_support.hpp"
#include "record/mcap_reader.hpp"
#include "record/session_msgs.hpp"
#include "support/test_tools.hpp"

namespace {

namespace fs = std::filesystem;
using openmaster::app_test::digests;
using openmaster::app_test::load;
using openmaster::app_test::Result;
using openmaster::app_test::run;

class SimCommand : public ::testing::Test {
 protected:
  static fs::path dir(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / ("openmaster_simtest_" + name);
    fs::remove_all(d);
    return d;
  }
  static Result sim(const std::string& args, const fs::path& out) {
    return run(std::string(OPENMASTER_EXE) + " sim " + args + " --out '" + out.string() + "'");
  }
};

TEST_F(SimCommand, BenchSummaryHasTheDocumentedFieldsAndPaperLikeFigures) {
  const fs::path out = dir("bench");
  const Result r = sim("--scenario bench --duration 24 --seed 3", out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json s = load(out / "summary.json");
  EXPECT_EQ(s["scenario"], "bench");
  EXPECT_EQ(s["seed"], 3);
  EXPECT_GT(s["realtime_factor"].get<double>(), 0.0);
  EXPECT_EQ(s["recording"]["dropped"], 0);
  EXPECT_EQ(s["recording"]["messages"], s["recording"]["read_back"]);
  EXPECT_EQ(s["link"]["published"], s["link"]["delivered"]);
  for (const char* side : {"right", "left"}) {
    const auto& h = s[side];
    ASSERT_TRUE(h.contains("tip_error_mm")) << side;
    // The follower's configured response is τ = 204 ms + 15 ms dead time; the fitted delay of
    // the whole chain (adapter, RCM, servo) lands near the paper's 230 ms.
    EXPECT_GT(h["delay_ms"].get<double>(), 200.0) << side;
    EXPECT_LT(h["delay_ms"].get<double>(), 260.0) << side;
    EXPECT_GT(h["tip_error_mm"]["raw_mean"].get<double>(),
              h["tip_error_mm"]["aligned_mean"].get<double>());
    EXPECT_LT(h["tip_error_mm"]["aligned_mean"].get<double>(), 1.0) << side;
    EXPECT_LT(h["rcm_deviation_mm"]["p99"].get<double>(), 0.5) << side;
    EXPECT_TRUE(h["clutch"].contains("releases"));
    EXPECT_TRUE(h["clutch"].contains("reengage_jump_um_median"));
    EXPECT_TRUE(h["clutch"].contains("release_drift_mm_median"));
    EXPECT_TRUE(h["wrist"].contains("duty"));
    EXPECT_TRUE(h["wrist"].contains("copper_loss_w"));
    EXPECT_TRUE(h["wrist"].contains("max_temp_c"));
    // Documented, not asserted at 0 here: unpaced, a cycle can only miss its slot in simulated
    // time, which the lockstep scheduler gives every cycle exactly. Deadlines that can really
    // be missed are checked on a paced run (SimUi.AClientThatNeverReads…).
    EXPECT_TRUE(h.contains("missed_deadlines")) << side;
    EXPECT_EQ(h["timing"]["master_state"]["lost"], 0);
    EXPECT_EQ(h["timing"]["master_state"]["gaps_over_20ms"], 0);
  }
  for (const char* loop : {"console_200hz", "follower_1khz"}) {
    for (const char* k : {"missed_deadlines", "overruns", "max_late_ms"}) {
      EXPECT_TRUE(s["loops"][loop].contains(k)) << loop << " " << k;
    }
  }
  EXPECT_TRUE(fs::exists(out / "report.html"));
}

TEST_F(SimCommand, SameSeedGivesBitIdenticalRecordedPayloads) {
  const fs::path a = dir("det_a"), b = dir("det_b"), c = dir("det_c");
  ASSERT_EQ(sim("--scenario clutch --duration 6 --seed 11", a).exit_code, 0);
  ASSERT_EQ(sim("--scenario clutch --duration 6 --seed 11", b).exit_code, 0);
  ASSERT_EQ(sim("--scenario clutch --duration 6 --seed 12", c).exit_code, 0);
  const std::string da = digests(a / "session.mcap");
  EXPECT_NE(da.find("/openmaster/right/master_state"), std::string::npos) << da;
  EXPECT_EQ(da, digests(b / "session.mcap"));
  EXPECT_NE(da, digests(c / "session.mcap"));
}

TEST_F(SimCommand, AnalyzeFindsTheFollowersTrueLagForTwoLags) {
  // The follower's response is set to a near-pure delay D (τ = 5 ms plus dead time D). The chain's
  // own lag (IK, servo, 1-kHz sampling) is measured once with D = 0; the delay the analysis finds
  // for D = 100 ms and D = 200 ms must then be that plus D, within ±5 ms.
  auto delay_for = [&](double dead_time_s, const std::string& name) {
    const fs::path out = dir(name);
    const fs::path cfg = fs::temp_directory_path() / ("openmaster_simtest_" + name + ".yaml");
    std::ofstream(cfg)
        << "follower:\n  rcm:\n    response: lag\n    tau_s: 0.005\n    dead_time_s: "
        << dead_time_s << "\n";
    const Result s =
        sim("--scenario bench --duration 12 --seed 4 --config '" + cfg.string() + "'", out);
    EXPECT_EQ(s.exit_code, 0) << s.output;
    const fs::path an = out / "analysis";
    const Result r = run(std::string(OPENMASTER_EXE) + " analyze '" +
                         (out / "session.mcap").string() + "' --out '" + an.string() + "' --quiet");
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return load(an / "summary.json")["right"]["delay_ms"].get<double>();
  };
  const double intrinsic = delay_for(0.0, "lag0");
  EXPECT_GT(intrinsic, 0.0);
  EXPECT_LT(intrinsic, 40.0);
  EXPECT_NEAR(delay_for(0.100, "lag100"), intrinsic + 100.0, 5.0);
  EXPECT_NEAR(delay_for(0.200, "lag200"), intrinsic + 200.0, 5.0);
}

// The practice scene (instruments with a wrist and jaws, pieces, a soft sac) under a whole
// session: the adapters and RCM controllers track as in the bench scene, and the summary says
// which scene it was. The follower command takes the scene for its simulated FR3s only.
TEST_F(SimCommand, PracticeSceneRunsAWholeSessionAndOnlyOnTheSimulatedFollower) {
  const fs::path out = dir("practice");
  const Result r = sim("--scene practice --scenario bench --duration 4 --seed 2", out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json s = load(out / "summary.json");
  EXPECT_EQ(s["scene"], "practice");
  for (const char* side : {"right", "left"}) {
    const double delay = s[side]["delay_ms"].get<double>();
    EXPECT_GT(delay, 150.0) << side;
    EXPECT_LT(delay, 300.0) << side;
    EXPECT_LT(s[side]["rcm_deviation_mm"]["p99"].get<double>(), 0.5) << side;
  }
  const Result bad = sim("--scene surgery", dir("practice_bad"));
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("--scene"), std::string::npos) << bad.output;
  const Result f =
      run(std::string(OPENMASTER_EXE) + " follower --scene practice --endpoint crtk --dump-config");
  EXPECT_EQ(f.exit_code, 2) << f.output;
  EXPECT_NE(f.output.find("the practice scene is the simulated FR3s'"), std::string::npos)
      << f.output;
}

// The practice scenario headless: the scripted operator places piece 0 in the target zone with the
// right instrument and retracts the sac with the left, within the force threshold; the task
// metrics (computed from the recorded channels) agree with what the operator did and with the
// scene's own truth recorded on /openmaster/scene/*; the same seed gives the same payloads per
// topic.
TEST_F(SimCommand, PracticeScenarioCompletesBothTasksAsTheSceneRecordsThemAndRepeats) {
  const fs::path a = dir("practice_a"), b = dir("practice_b");
  const Result ra = sim("--scenario practice --duration 24 --seed 3", a);
  ASSERT_EQ(ra.exit_code, 0) << ra.output;
  ASSERT_EQ(sim("--scenario practice --duration 24 --seed 3", b).exit_code, 0);
  const std::string da = digests(a / "session.mcap");
  EXPECT_NE(da.find("/openmaster/scene/objects"), std::string::npos) << da;
  EXPECT_NE(da.find("/openmaster/right/follower/instrument"), std::string::npos) << da;
  EXPECT_EQ(da, digests(b / "session.mcap"));

  const nlohmann::json s = load(a / "summary.json");
  std::printf("practice: %.1fx real time\n%s\n", s["realtime_factor"].get<double>(),
              s["task"].dump(1).c_str());
  EXPECT_EQ(s["scene"], "practice");
  const nlohmann::json& op = s["practice_operator"];
  const nlohmann::json& task = s["task"];
  EXPECT_TRUE(op["right"]["done"].get<bool>()) << op;
  EXPECT_FALSE(op["right"]["failed"].get<bool>()) << op;
  EXPECT_TRUE(op["left"]["done"].get<bool>()) << op;
  EXPECT_FALSE(op["left"]["failed"].get<bool>()) << op;
  EXPECT_EQ(op["right"]["placed"].get<int>(), 1);
  ASSERT_EQ(task["completed"].get<int>(), 2) << task;
  // The grasps the recording shows are the operator's closures at the piece.
  EXPECT_EQ(task["grasp_attempts"].get<int>(), op["right"]["attempts"].get<int>());
  EXPECT_EQ(task["grasp_successes"].get<int>(), 1);
  EXPECT_EQ(task["objects_dropped"].get<int>(), 0);
  EXPECT_EQ(task["instrument_collisions"].get<int>(), 0);
  for (const auto& t : task["tasks"]) {
    EXPECT_TRUE(t["completed"].get<bool>()) << t;
    EXPECT_GT(t["time_s"].get<double>(), 0.0) << t;
    if (t["name"] == "pick_and_place") {
      EXPECT_EQ(t["arm"], "right");
      EXPECT_GE(t["max_lift_mm"].get<double>(), 20.0);  // lifted at least 2 cm
      // Completed before the operator, who rises after releasing, called its task done.
      EXPECT_LT(t["completed_s"].get<double>(), op["right"]["done_s"].get<double>());
    } else {
      EXPECT_EQ(t["name"], "retraction");
      EXPECT_EQ(t["arm"], "left");
      EXPECT_TRUE(t["force_ok"].get<bool>()) << t;
      EXPECT_GE(t["max_displacement_mm"].get<double>(), task["retraction_target_mm"].get<double>());
      EXPECT_LT(t["peak_force_n"].get<double>(), task["force_threshold_n"].get<double>());
    }
  }
  // The scene's truth at the end of the recording: piece 0 rests in the target zone.
  openmaster::record::McapReader reader;
  ASSERT_TRUE(reader.open(a / "session.mcap").ok());
  uint16_t objects = 0;
  for (const auto& [id, ch] : reader.channels()) {
    if (ch.topic == "/openmaster/scene/objects") objects = id;
  }
  openmaster::record::PracticeObjectsMsg last;
  int n = 0;
  (void)reader.read_messages([&](const openmaster::record::McapMessageView& m) {
    if (m.channel_id == objects && openmaster::record::decode_cdr(m.data, last)) ++n;
  });
  EXPECT_EQ(n, 24 * 50);  // 50 Hz over the 24-s session
  ASSERT_GE(last.pieces, 1U);
  EXPECT_TRUE(last.piece_in_target[0]);
  const double dx = last.piece_position_m[0][0] - last.target_center_m[0];
  const double dy = last.piece_position_m[0][1] - last.target_center_m[1];
  EXPECT_LT(std::hypot(dx, dy), last.target_radius_m);
}

TEST_F(SimCommand, BadArgumentsAreClearErrors) {
  const Result r = sim("--scenario surgery", dir("bad"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--scenario surgery: expected bench, clutch, procedure"),
            std::string::npos)
      << r.output;
  const fs::path cfg = fs::temp_directory_path() / "openmaster_simtest_bad.yaml";
  std::ofstream(cfg) << "follower:\n  adapter:\n    scale: fast\n";
  const Result r2 = sim("--config '" + cfg.string() + "'", dir("bad2"));
  EXPECT_NE(r2.exit_code, 0);
  EXPECT_NE(r2.output.find("follower.adapter.scale"), std::string::npos) << r2.output;
}

TEST(AnalyzeCommand, NonMcapInputIsAClearError) {
  const fs::path bad = fs::temp_directory_path() / "openmaster_not_a_recording.mcap";
  std::ofstream(bad) << "hello\n";
  const Result r = run(std::string(OPENMASTER_EXE) + " analyze '" + bad.string() + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find(bad.string()), std::string::npos) << r.output;
}

TEST(AnalyzeCommand, TruncatedRecordingIsAnalysedAsFarAsItGoesAndSaysSo) {
  const fs::path out = fs::temp_directory_path() / "openmaster_simtest_truncated";
  fs::remove_all(out);
  const Result s = run(std::string(OPENMASTER_EXE) +
                       " sim --scenario clutch --duration 4 --seed 9 --out '" + out.string() + "'");
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const fs::path full = out / "session.mcap";
  const fs::path cut = out / "cut.mcap";
  const auto size = fs::file_size(full);
  fs::copy_file(full, cut);
  fs::resize_file(cut, size * 3 / 5);  // as if the process had been killed
  const Result r = run(std::string(OPENMASTER_EXE) + " analyze '" + cut.string() + "' --out '" +
                       (out / "analysis").string() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("read stopped early"), std::string::npos) << r.output;
  const nlohmann::json j = load(out / "analysis" / "summary.json");
  EXPECT_TRUE(j["source"]["truncated"].get<bool>());
  const uint64_t all = load(out / "summary.json")["recording"]["messages"].get<uint64_t>();
  const auto kept = j["source"]["messages"].get<uint64_t>();
  EXPECT_GT(kept, all / 3);
  EXPECT_LT(kept, all);
  EXPECT_TRUE(j.contains("right")) << j.dump(1);
}

// report.html in Debian's Chromium (playwright-core, tests/analysis/js): analyse a clutch session
// against a reference directory of two sessions (so every section, including the normalised-metric
// chart, is present), open the report offline, and check that every plot rasterises with coloured
// data drawn inside its axes, nothing is fetched from the network, and the page reports no error.
TEST(AnalyzeCommand, ReportRendersInHeadlessChromiumWithEveryPlotDrawn) {
  // Chromium, node and the npm tools of tests/analysis/js: a missing one fails the test naming
  // it (support/test_tools.hpp).
  OPENMASTER_REQUIRE_TOOL(openmaster::test_tools::need_chromium());
  OPENMASTER_REQUIRE_TOOL(openmaster::test_tools::need_node());
  const fs::path js = openmaster::test_tools::js_dir("tests/analysis/js");
  OPENMASTER_REQUIRE_TOOL(openmaster::test_tools::need_npm_packages(js, {"playwright-core"}));

  const fs::path root = fs::temp_directory_path() / "openmaster_report_render";
  fs::remove_all(root);
  for (const char* seed : {"21", "22"}) {
    const Result s =
        run(std::string(OPENMASTER_EXE) + " sim --scenario clutch --duration 8 --seed " + seed +
            " --out '" + (root / "ref" / seed).string() + "'");
    ASSERT_EQ(s.exit_code, 0) << s.output;
  }
  const fs::path an = root / "analysis";
  const Result a =
      run(std::string(OPENMASTER_EXE) + " analyze '" + (root / "ref/21/session.mcap").string() +
          "' --reference '" + (root / "ref").string() + "' --out '" + an.string() + "' --quiet");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  std::ifstream in(an / "report.html");
  const std::string html((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  int plots_in_html = 0;
  for (auto pos = html.find("<svg class=\"plot\""); pos != std::string::npos;
       pos = html.find("<svg class=\"plot\"", pos + 1)) {
    ++plots_in_html;
  }
  EXPECT_NE(html.find("Normalised metrics"), std::string::npos);

  const fs::path shot = root / "report.png";
  const Result r = run("node '" + (js / "report_check.mjs").string() + "' '" +
                       (an / "report.html").string() + "' '" + shot.string() + "'");
  const auto brace = r.output.rfind("{\"errors\"");
  ASSERT_NE(brace, std::string::npos) << r.output;
  const nlohmann::json out = nlohmann::json::parse(r.output.substr(brace), nullptr, false);
  ASSERT_FALSE(out.is_discarded()) << r.output;
  EXPECT_EQ(r.exit_code, 0) << out.dump(1);
  EXPECT_TRUE(out["external"].empty())
      << "the report fetched from the network: " << out["external"];
  for (const auto& e : out["errors"]) ADD_FAILURE() << "page error: " << e;
  EXPECT_TRUE(fs::file_size(shot) > 10000) << shot;
  ASSERT_GE(plots_in_html, 8);
  ASSERT_EQ(out["plots"].size(), static_cast<std::size_t>(plots_in_html));
  for (const auto& p : out["plots"]) {
    const std::string what = p.dump();
    EXPECT_EQ(p["error"], "") << what;
    EXPECT_GT(p["width"].get<int>(), 200) << what;
    EXPECT_GT(p["height"].get<int>(), 100) << what;
    EXPECT_GT(p["declared_drawn"].get<int>(), 0) << what;
    EXPECT_GT(p["data_pixels"].get<int>(), 40) << what;  // coloured data, not just axes and text
    EXPECT_GE(p["colours"].get<int>(), 3) << what;
  }
  std::printf("report: %zu plots rendered; screenshot %s\n", out["plots"].size(), shot.c_str());
  fs::remove_all(root / "ref");
}

}  // namespace
