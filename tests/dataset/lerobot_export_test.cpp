// `openmaster export --lerobot` end to end: a simulated session (`openmaster sim`) exported in
// both LeRobot layouts, per session and per engagement, native and Versius-shaped; the datasets
// read back by independent readers (tests/dataset/js: hyparquet's read_parquet.mjs for values,
// validate_lerobot.mjs for LeRobot's schema, lengths, indices, timestamps and recomputed
// statistics). The values are checked against the recording itself, read here from the MCAP
// file and resampled by the rule the exporter states (linear between the samples around a frame,
// flags from the last sample at or before it).

#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "link/messages.hpp"
#include "record/cdr.hpp"
#include "record/mcap_reader.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_layout.hpp"
#include "record/session_msgs.hpp"
#include "support/test_tools.hpp"

namespace {

namespace fs = std::filesystem;
namespace ses = openmaster::record::session;
using nlohmann::json;
using openmaster::test_tools::shell;

const fs::path kJsDir = openmaster::test_tools::js_dir("tests/dataset/js");

std::string prepare_node() {
  if (std::string why = openmaster::test_tools::need_node(); !why.empty()) return why;
  return openmaster::test_tools::need_npm_packages(kJsDir, {"hyparquet", "hyparquet-compressors"});
}

json load_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

std::vector<json> load_jsonl(const fs::path& p) {
  std::ifstream in(p);
  std::vector<json> out;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(json::parse(line));
  }
  return out;
}

// A hand's streams as recorded: log time (ns) and values.
struct Samples {
  std::vector<int64_t> t;
  std::vector<std::vector<double>> v;
};

struct Recording {
  std::map<std::string, Samples> master, target;  // by side
};

template <typename Msg>
bool decode(std::span<const uint8_t> data, Msg& m) {
  openmaster::record::CdrReader r(data);
  using openmaster::record::decode;
  using openmaster::record::ros::decode;
  return decode(r, m) && r.ok();
}

Recording read_recording(const fs::path& path) {
  openmaster::record::McapReader reader;
  EXPECT_TRUE(reader.open(path).ok());
  Recording rec;
  (void)reader.read_messages([&](const openmaster::record::McapMessageView& m) {
    std::string_view side, suffix;
    if (!ses::split_topic(reader.channels().at(m.channel_id).topic, side, suffix)) return;
    const auto t = static_cast<int64_t>(m.log_time_ns);
    if (suffix == ses::kMasterState.suffix) {
      openmaster::link::MasterState x;
      ASSERT_TRUE(decode(m.data, x));
      Samples& s = rec.master[std::string(side)];
      s.t.push_back(t);
      s.v.push_back({x.position_W_m[0], x.position_W_m[1], x.position_W_m[2],
                     x.orientation_W_xyzw[0], x.orientation_W_xyzw[1], x.orientation_W_xyzw[2],
                     x.orientation_W_xyzw[3], x.wrist_rad[0], x.wrist_rad[1], x.grasp,
                     x.engaged() ? 1.0 : 0.0});
    } else if (suffix == ses::kToolTarget.suffix) {
      openmaster::link::ToolTarget x;
      ASSERT_TRUE(decode(m.data, x));
      Samples& s = rec.target[std::string(side)];
      s.t.push_back(t);
      s.v.push_back(
          {x.tip_F_m[0], x.tip_F_m[1], x.tip_F_m[2], x.roll_rad, x.jaw, x.hold ? 1.0 : 0.0});
    }
  });
  return rec;
}

// Value k of a stream at time t: linear between the samples around t, or the last sample at or
// before t (hold); the first / last sample outside the stream's span.
double expected_at(const Samples& s, int64_t t, std::size_t k, bool hold) {
  std::size_t i = 0;
  while (i + 1 < s.t.size() && s.t[i + 1] <= t) ++i;
  if (hold || t <= s.t.front() || i + 1 >= s.t.size()) return s.v[i][k];
  const double f = static_cast<double>(t - s.t[i]) / static_cast<double>(s.t[i + 1] - s.t[i]);
  return s.v[i][k] + f * (s.v[i + 1][k] - s.v[i][k]);
}

class LerobotExport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("openmaster_lerobot_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    // A clutch session: both hands, several engagements.
    const auto r =
        shell(std::string(OPENMASTER_EXE) + " sim --scenario clutch --duration 8 --seed 3 --out '" +
              (*dir_ / "s").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  void SetUp() override { OPENMASTER_REQUIRE_TOOL(prepare_node()); }

  static fs::path session() { return *dir_ / "s/session.mcap"; }
  static openmaster::test_tools::ShellResult exporter(const std::string& args) {
    return shell(std::string(OPENMASTER_EXE) + " export " + args);
  }
  static json node_json(const std::string& args, int expect_code = 0) {
    const fs::path err = *dir_ / "node.err";
    const auto r =
        shell("cd '" + kJsDir.string() + "' && node " + args + " 2>'" + err.string() + "'");
    EXPECT_EQ(r.exit_code, expect_code)
        << args << "\n"
        << r.output.substr(0, 4000) << shell("cat '" + err.string() + "'").output;
    try {
      return json::parse(r.output);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not JSON from node " << args << ": " << e.what();
      return json::object();
    }
  }
  static inline fs::path* dir_ = nullptr;
};

TEST_F(LerobotExport, ASessionReadBackByAnIndependentReaderIsTheRecordingResampled) {
  const fs::path out = *dir_ / "v21";
  const auto r = exporter("--lerobot '" + out.string() + "' '" + session().string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json info = load_json(out / "meta/info.json");
  EXPECT_EQ(info["codebase_version"], "v2.1");
  EXPECT_EQ(info["fps"], 60.0);
  const auto& snames = info["features"]["observation.state"]["names"];
  const auto& anames = info["features"]["action"]["names"];
  ASSERT_EQ(snames.size(), 46u);  // 23 per hand
  ASSERT_EQ(anames.size(), 12u);  // 6 per hand
  EXPECT_EQ(snames[0], "right.tool_W_x_m");
  EXPECT_EQ(snames[23], "left.tool_W_x_m");
  EXPECT_EQ(anames[6], "left.target_tip_F_x_m");

  const json got =
      node_json("read_parquet.mjs '" + (out / "data/chunk-000/episode_000000.parquet").string() +
                "' --no-pages");
  const json& state = got["columns"]["observation.state"];
  const json& action = got["columns"]["action"];
  const json& ts = got["columns"]["timestamp"];
  const std::vector<json> episodes = load_jsonl(out / "meta/episodes.jsonl");
  ASSERT_EQ(episodes.size(), 1u);
  ASSERT_EQ(state.size(), episodes[0]["length"].get<std::size_t>());
  EXPECT_EQ(info["total_frames"], state.size());

  // Against the recording: frame k at t0 + k/60 s of log time, t0 the first MasterState.
  const Recording rec = read_recording(session());
  ASSERT_EQ(rec.master.size(), 2u);
  const int64_t t0 = std::min(rec.master.at("right").t.front(), rec.master.at("left").t.front());
  const int64_t t1 = std::max(rec.master.at("right").t.back(), rec.master.at("left").t.back());
  EXPECT_EQ(state.size(), static_cast<std::size_t>((t1 - t0) * 60 / 1'000'000'000) + 1);
  std::size_t exact = 0;
  double worst = 0.0;
  for (std::size_t k = 0; k < state.size(); ++k) {
    const int64_t t = t0 + std::llround(static_cast<double>(k) * 1e9 / 60.0);
    EXPECT_NEAR(ts[k].get<double>(), static_cast<double>(k) / 60.0, 1e-6);
    for (const auto& [side, off, aoff] : {std::tuple{"right", 0, 0}, std::tuple{"left", 23, 6}}) {
      const Samples& m = rec.master.at(side);
      // Position, wrist and grasp (linear), clutch (held).
      for (const std::size_t i : {0u, 1u, 2u, 7u, 8u, 9u}) {
        const double want = expected_at(m, t, i, false);
        const double have = state[k][static_cast<std::size_t>(off) + i].get<double>();
        worst = std::max(worst, std::abs(have - want));
        ASSERT_NEAR(have, want, 1e-6 + 1e-6 * std::abs(want))
            << side << " frame " << k << " " << snames[off + i];
      }
      ASSERT_EQ(state[k][static_cast<std::size_t>(off) + 10].get<double>(),
                expected_at(m, t, 10, true))
          << side << " frame " << k << " clutch";
      // The orientation: a unit quaternion between the samples around the frame.
      double n = 0;
      for (std::size_t i = 3; i < 7; ++i)
        n += std::pow(state[k][static_cast<std::size_t>(off) + i].get<double>(), 2);
      ASSERT_NEAR(n, 1.0, 1e-5);
      const Samples& a = rec.target.at(side);
      for (const std::size_t i : {0u, 1u, 2u, 4u}) {
        const double want = expected_at(a, t, i, false);
        ASSERT_NEAR(action[k][static_cast<std::size_t>(aoff) + i].get<double>(), want,
                    1e-6 + 1e-6 * std::abs(want))
            << side << " frame " << k << " " << anames[aoff + i];
      }
      ASSERT_EQ(action[k][static_cast<std::size_t>(aoff) + 5].get<double>(),
                expected_at(a, t, 5, true));
      if (std::find(m.t.begin(), m.t.end(), t) != m.t.end()) ++exact;
    }
  }
  std::printf("%zu frames; %zu frame-hand pairs on a sample's time; worst |Δ| %.3g\n", state.size(),
              exact, worst);

  // The statistics in meta/ against the values read back.
  const std::vector<json> stats = load_jsonl(out / "meta/episodes_stats.jsonl");
  ASSERT_EQ(stats.size(), 1u);
  for (const std::size_t i : {0u, 9u, 30u}) {
    double lo = INFINITY, hi = -INFINITY, sum = 0;
    for (const auto& row : state) {
      const double x = row[i].get<double>();
      lo = std::min(lo, x);
      hi = std::max(hi, x);
      sum += x;
    }
    const json& s = stats[0]["stats"]["observation.state"];
    EXPECT_EQ(s["min"][i].get<double>(), lo) << snames[i];
    EXPECT_EQ(s["max"][i].get<double>(), hi) << snames[i];
    EXPECT_NEAR(s["mean"][i].get<double>(), sum / static_cast<double>(state.size()), 1e-9)
        << snames[i];
  }
  EXPECT_EQ(stats[0]["stats"]["observation.state"]["count"][0], state.size());
  const json v = node_json("validate_lerobot.mjs '" + out.string() + "'");
  EXPECT_TRUE(v.value("ok", false)) << v.dump(2).substr(0, 3000);
}

TEST_F(LerobotExport, BothLayoutsPerSessionAndPerEngagementValidateAgainstLeRobotsSchema) {
  const Recording rec = read_recording(session());
  // Engaged runs of any hand on the 60 Hz frames, ≥ 0.5 s (30 frames) each: the episodes.
  const int64_t t0 = std::min(rec.master.at("right").t.front(), rec.master.at("left").t.front());
  const int64_t t1 = std::max(rec.master.at("right").t.back(), rec.master.at("left").t.back());
  const std::size_t frames = static_cast<std::size_t>((t1 - t0) * 60 / 1'000'000'000) + 1;
  std::vector<std::size_t> runs;
  std::size_t run = 0;
  for (std::size_t k = 0; k <= frames; ++k) {
    bool engaged = false;
    if (k < frames) {
      const int64_t t = t0 + std::llround(static_cast<double>(k) * 1e9 / 60.0);
      for (const auto& [side, m] : rec.master)
        engaged = engaged || expected_at(m, t, 10, true) > 0.5;
    }
    if (engaged) {
      ++run;
    } else {
      if (run >= 30) runs.push_back(run);
      run = 0;
    }
  }
  ASSERT_GE(runs.size(), 2u) << "the clutch scenario engages more than once";

  for (const std::string layout : {"v2.1", "v3.0"}) {
    for (const std::string split : {"session", "engagement"}) {
      SCOPED_TRACE(layout + " per " + split);
      const fs::path out = *dir_ / (layout + "_" + split);
      // Two sessions (the same recording twice): indices run on across them.
      const auto r =
          exporter("--lerobot '" + out.string() + "' --layout " + layout + " --episodes " + split +
                   " '" + session().string() + "' '" + session().string() + "'");
      ASSERT_EQ(r.exit_code, 0) << r.output;
      const json v = node_json("validate_lerobot.mjs '" + out.string() + "'");
      EXPECT_TRUE(v.value("ok", false)) << v.dump(2).substr(0, 3000);
      const std::size_t want_episodes = split == "session" ? 2 : 2 * runs.size();
      EXPECT_EQ(v["episodes"], want_episodes);
      std::size_t want_frames = 0;
      for (std::size_t n : runs) want_frames += n;
      EXPECT_EQ(v["frames"], split == "session" ? 2 * frames : 2 * want_frames);
    }
  }
}

TEST_F(LerobotExport, TheVersiusLayoutPutsTheHandsInTheClinicalSlices) {
  const fs::path out = *dir_ / "versius";
  const auto r = exporter("--lerobot '" + out.string() +
                          "' --versius --translation-scaling 0.333 '" + session().string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json info = load_json(out / "meta/info.json");
  const auto& an = info["features"]["action"]["names"];
  const auto& sn = info["features"]["observation.state"]["names"];
  ASSERT_EQ(an.size(), 100u);
  ASSERT_EQ(sn.size(), 100u);
  EXPECT_EQ(an[0], "x_left");
  EXPECT_EQ(an[6], "quat_w_left");
  EXPECT_EQ(an[10], "pince_left");
  EXPECT_EQ(an[13], "x_right");
  EXPECT_EQ(an[23], "pince_right");
  EXPECT_EQ(sn[12], "translationscaling");
  EXPECT_EQ(sn[16], "hapticengaged_left");
  const json v = node_json("validate_lerobot.mjs '" + out.string() + "' --dump-episode 0");
  EXPECT_TRUE(v.value("ok", false)) << v.dump(2).substr(0, 3000);
  const json& action = v["episode"]["columns"]["action"];
  const json& state = v["episode"]["columns"]["observation.state"];
  const Recording rec = read_recording(session());
  const int64_t t0 = std::min(rec.master.at("right").t.front(), rec.master.at("left").t.front());
  for (std::size_t k = 0; k < action.size(); k += 7) {
    const int64_t t = t0 + std::llround(static_cast<double>(k) * 1e9 / 60.0);
    EXPECT_NEAR(action[k][0].get<double>(), expected_at(rec.master.at("left"), t, 0, false), 1e-6);
    EXPECT_NEAR(action[k][13 + 2].get<double>(), expected_at(rec.master.at("right"), t, 2, false),
                1e-6);
    EXPECT_NEAR(action[k][23].get<double>(), expected_at(rec.master.at("right"), t, 9, false),
                1e-6);
    EXPECT_EQ(state[k][17].get<double>(), expected_at(rec.master.at("right"), t, 10, true));
    EXPECT_NEAR(state[k][12].get<double>(), 0.333, 1e-6);
    for (std::size_t i = 26; i < 100; ++i) ASSERT_EQ(action[k][i].get<double>(), 0.0);  // padding
  }
}

TEST_F(LerobotExport, BadInputIsRefusedNamingItAndNothingIsLeftBehind) {
  const fs::path out = *dir_ / "bad";
  auto refused = [&](const std::string& args, const std::string& says) {
    const auto r = exporter(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(says), std::string::npos) << args << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << args;
  };
  refused("--lerobot '" + out.string() + "' /nonexistent/s.mcap", "/nonexistent/s.mcap");
  const fs::path text = *dir_ / "not_mcap.mcap";
  std::ofstream(text) << "this is not a recording\n";
  refused("--lerobot '" + out.string() + "' '" + text.string() + "'", text.string());
  refused("--lerobot '" + out.string() + "' --layout v9 '" + session().string() + "'",
          "layout 'v9' (v2.1 or v3.0)");
  refused("--lerobot '" + out.string() + "' --episodes hourly '" + session().string() + "'",
          "--episodes 'hourly'");
  fs::create_directories(out / "keep");
  const auto r = exporter("--lerobot '" + out.string() + "' '" + session().string() + "'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("exists (not overwritten)"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(out / "keep"));
  fs::remove_all(out);
  for (const auto& e : fs::directory_iterator(*dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
}

}  // namespace
