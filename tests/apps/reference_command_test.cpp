// `openmaster reference import` and `analyze --reference FILE` end to end.
//  - An Open-H-shaped CMR Versius dataset written by an independent writer
//    (tests/dataset/js/write_dataset.mjs, arrow-rs and hyparquet-writer files) imports with the
//    metrics of its values: the test takes the Versius slices by name itself, groups the episodes
//    by the recording key it added, builds each hand's series and computes the metrics and the
//    2-minute windows with its own slicing.
//  - A simulated procedure session against a synthetic reference file with known medians and IQRs
//    (9 hands: each metric's values chosen so the median and quartiles are sample values): every
//    hand's normalised metrics, the session's own quartiles over its 2-minute windows and the
//    pooled speed curve match the test's computation; the report has the in-vivo panels for
//    both hands.

#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/session_reader.hpp"
#include "dataset/parquet.hpp"
#include "support/test_tools.hpp"

namespace {

namespace fs = std::filesystem;
namespace an = openmaster::analysis;
namespace pq = openmaster::dataset::parquet;
using nlohmann::json;
using openmaster::test_tools::shell;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

fs::path scratch(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("openmaster_ref_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

json load_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// The five metrics as summary.json and the reference file state them.
std::array<double, 5> five(const an::OperatorMetrics& m) {
  return {m.clutch_releases_per_min, m.hand_recentring_m * 1e3, m.manipulating_share,
          m.grip_movements_per_engaged_min, m.handle_angular_speed_rad_s * kRadToDeg};
}

// Quantile q of values (linear between order statistics at (n − 1)·q).
double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// The metrics of each full 2-minute window [t0 + k·120 s, t0 + (k+1)·120 s) of a hand.
std::vector<std::array<double, 5>> windows_of(const an::HandData& h, const an::OperatorOptions& o) {
  std::vector<std::array<double, 5>> out;
  const auto& m = h.master;
  const int64_t w = 120'000'000'000;
  for (int64_t start = m.t_ns.front(); start + w <= m.t_ns.back(); start += w) {
    an::HandData part;
    for (std::size_t i = 0; i < m.size(); ++i) {
      if (m.t_ns[i] < start || m.t_ns[i] >= start + w) continue;
      part.master.t_ns.push_back(m.t_ns[i]);
      part.master.p_W_m.push_back(m.p_W_m[i]);
      part.master.q_W.push_back(m.q_W[i]);
      part.master.grasp.push_back(m.grasp[i]);
      part.master.engaged.push_back(m.engaged[i]);
    }
    out.push_back(five(an::operator_metrics(part, o)));
  }
  return out;
}

class ReferenceCommand : public ::testing::Test {
 protected:
  static openmaster::test_tools::ShellResult om(const std::string& args) {
    return shell(std::string(OPENMASTER_EXE) + " " + args);
  }
};

TEST_F(ReferenceCommand, AnIndependentWritersVersiusDatasetImportsWithTheMetricsOfItsValues) {
  OPENMASTER_REQUIRE_TOOL(openmaster::test_tools::need_node());
  const fs::path js = openmaster::test_tools::js_dir("tests/dataset/js");
  OPENMASTER_REQUIRE_TOOL(
      openmaster::test_tools::need_npm_packages(js, {"parquet-wasm", "hyparquet"}));
  for (const std::string layout : {"v2.1", "v3.0"}) {
    SCOPED_TRACE(layout);
    const fs::path dir = scratch("import_" + layout);
    // 3 episodes of 125 s at 60 Hz (one full 2-minute window each), every writer variant.
    const auto w = shell("cd '" + js.string() + "' && node write_dataset.mjs '" + dir.string() +
                         "' --layout " + layout + " --episodes 3 --frames 7500 --fps 60 " +
                         "--episodes-per-file 2 --variants A,B,G");
    ASSERT_EQ(w.exit_code, 0) << w.output;
    // Episodes 0 and 1 are one recording ("A"), episode 2 another ("B"): v2.1 by a key in
    // meta/episodes.jsonl; the v3.0 layout has none (one recording per episode).
    const std::map<int64_t, std::string> key = {{0, "A"}, {1, "A"}, {2, "B"}};
    if (layout == "v2.1") {
      std::ifstream in(dir / "meta/episodes.jsonl");
      std::string all;
      for (std::string line; std::getline(in, line);) {
        if (line.empty()) continue;
        json e = json::parse(line);
        e["recording"] = key.at(e["episode_index"].get<int64_t>());
        all += e.dump() + "\n";
      }
      in.close();
      std::ofstream(dir / "meta/episodes.jsonl") << all;
    }
    const fs::path out = dir / "ref.json";
    const auto r = om("reference import '" + dir.string() + "' --out '" + out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json ref = load_json(out);

    // The test's own reading: slices by name, rows per episode from every data file.
    const json info = load_json(dir / "meta/info.json");
    auto at = [&](const char* feature, const std::string& name) {
      const auto& names = info["features"][feature]["names"];
      for (std::size_t i = 0; i < names.size(); ++i) {
        if (names[i] == name) return i;
      }
      ADD_FAILURE() << "no " << name;
      return std::size_t{0};
    };
    std::map<int64_t, std::array<an::HandData, 2>> episode;  // left, right
    std::map<int64_t, std::vector<double>> scaling;
    for (const auto& e : fs::recursive_directory_iterator(dir / "data")) {
      if (e.path().extension() != ".parquet") continue;
      const pq::Reader f = pq::Reader::open(e.path().string());
      const pq::Column a = f.read_column(*f.find("action")),
                       s = f.read_column(*f.find("observation.state")),
                       t = f.read_column(*f.find("timestamp")),
                       ep = f.read_column(*f.find("episode_index"));
      auto val = [](const pq::Column& c, std::size_t k) {
        return c.type == pq::Type::kFloat ? static_cast<double>(c.f32[k]) : c.f64[k];
      };
      for (std::size_t row = 0; row < a.rows(); ++row) {
        const auto a0 = static_cast<std::size_t>(a.offsets[row]);
        const auto s0 = static_cast<std::size_t>(s.offsets[row]);
        scaling[ep.i64[row]].push_back(val(s, s0 + at("observation.state", "translationscaling")));
        for (std::size_t h = 0; h < 2; ++h) {
          const std::string side = h == 0 ? "left" : "right";
          auto& m = episode[ep.i64[row]][h].master;
          m.t_ns.push_back(std::llround(static_cast<double>(t.f32[row]) * 1e9));
          m.p_W_m.emplace_back(val(a, a0 + at("action", "x_" + side)),
                               val(a, a0 + at("action", "y_" + side)),
                               val(a, a0 + at("action", "z_" + side)));
          Eigen::Quaterniond q(val(a, a0 + at("action", "quat_w_" + side)),
                               val(a, a0 + at("action", "quat_x_" + side)),
                               val(a, a0 + at("action", "quat_y_" + side)),
                               val(a, a0 + at("action", "quat_z_" + side)));
          m.q_W.push_back(q.normalized());
          m.grasp.push_back(std::clamp(val(a, a0 + at("action", "pince_" + side)), 0.0, 1.0));
          m.engaged.push_back(
              val(s, s0 + at("observation.state", "hapticengaged_" + side)) > 0.5 ? 1 : 0);
        }
      }
    }
    // Recordings: v2.1 by the key (A = episodes 0+1, the second one's time after the first's),
    // v3.0 one per episode.
    std::vector<std::vector<int64_t>> recordings =
        layout == "v2.1" ? std::vector<std::vector<int64_t>>{{0, 1}, {2}}
                         : std::vector<std::vector<int64_t>>{{0}, {1}, {2}};
    ASSERT_EQ(ref["recordings"].size(), recordings.size());
    for (std::size_t ri = 0; ri < recordings.size(); ++ri) {
      std::array<an::HandData, 2> hands;
      std::vector<double> sc;
      int64_t offset = 0, last = -1;
      for (int64_t e : recordings[ri]) {
        if (last >= 0) offset = last + 16'666'667;
        for (std::size_t h = 0; h < 2; ++h) {
          const auto& m = episode[e][h].master;
          auto& d = hands[h].master;
          for (std::size_t i = 0; i < m.size(); ++i) {
            d.t_ns.push_back(m.t_ns[i] + offset);
            d.p_W_m.push_back(m.p_W_m[i]);
            d.q_W.push_back(m.q_W[i]);
            d.grasp.push_back(m.grasp[i]);
            d.engaged.push_back(m.engaged[i]);
          }
        }
        last = hands[0].master.t_ns.back();
        sc.insert(sc.end(), scaling[e].begin(), scaling[e].end());
      }
      std::nth_element(sc.begin(), sc.begin() + static_cast<std::ptrdiff_t>(sc.size() / 2),
                       sc.end());
      an::OperatorOptions opt;
      opt.motion_scale = sc[sc.size() / 2];
      const json& rec = ref["recordings"][ri];
      EXPECT_NEAR(rec["translation_scaling"].get<double>(), opt.motion_scale, 1e-12);
      ASSERT_EQ(rec["hands"].size(), 2u);
      for (std::size_t h = 0; h < 2; ++h) {
        const json& hand = rec["hands"][h];
        EXPECT_EQ(hand["side"], h == 0 ? "left" : "right");
        const an::OperatorMetrics m = an::operator_metrics(hands[h], opt);
        const auto want = five(m);
        for (std::size_t k = 0; k < 5; ++k) {
          EXPECT_NEAR(hand["metrics"][k].get<double>(), want[k], 1e-9 * (1 + std::abs(want[k])))
              << "recording " << ri << " hand " << h << " metric " << k;
        }
        const auto windows = windows_of(hands[h], opt);
        ASSERT_EQ(hand["windows"].size(), windows.size());
        ASSERT_GE(windows.size(), 1u);
        for (std::size_t wi = 0; wi < windows.size(); ++wi) {
          for (std::size_t k = 0; k < 5; ++k) {
            EXPECT_NEAR(hand["windows"][wi][k].get<double>(), windows[wi][k],
                        1e-9 * (1 + std::abs(windows[wi][k])));
          }
        }
        ASSERT_EQ(hand["tip_speed_quantiles_m_s"].size(), 101u);
        for (const double q : {0.1, 0.5, 0.9}) {
          EXPECT_NEAR(
              hand["hand_speed_quantiles_m_s"][static_cast<std::size_t>(q * 100)].get<double>(),
              quantile(m.hand_speed_m_s, q), 1e-12);
          EXPECT_NEAR(
              hand["tip_speed_quantiles_m_s"][static_cast<std::size_t>(q * 100)].get<double>(),
              quantile(m.tip_speed_m_s, q), 1e-12);
        }
      }
    }
    fs::remove_all(dir);
  }
}

TEST_F(ReferenceCommand, AnUnreadableDatasetIsRefusedSayingWhere) {
  const fs::path dir = scratch("bad");
  auto refused = [&](const std::string& says) {
    const auto r =
        om("reference import '" + dir.string() + "' --out '" + (dir / "r.json").string() + "'");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(says), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir / "r.json"));
  };
  refused("no meta/info.json (not a LeRobot dataset)");
  fs::create_directories(dir / "meta");
  std::ofstream(dir / "meta/info.json") << R"({"codebase_version": "v1.6", "features": {}})";
  refused("codebase_version 'v1.6'");
  std::ofstream(dir / "meta/info.json")
      << R"({"codebase_version": "v2.1", "chunks_size": 1000, "fps": 60,
            "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
            "features": {"action": {"dtype": "float32", "shape": [100], "names": null},
                         "observation.state": {"dtype": "float32", "shape": [100], "names": null}}})";
  std::ofstream(dir / "meta/episodes.jsonl") << "{\"episode_index\": 0, \"length\": 10}\n";
  refused("missing data file " + (dir / "data/chunk-000/episode_000000.parquet").string());
  fs::create_directories(dir / "data/chunk-000");
  std::ofstream(dir / "data/chunk-000/episode_000000.parquet") << "PAR1 not really";
  refused("parquet " + (dir / "data/chunk-000/episode_000000.parquet").string());
  std::ofstream(dir / "meta/episodes.jsonl") << "{\"episode_index\": 0, \"length\": 10\n";
  refused("meta/episodes.jsonl line 1");
  fs::remove_all(dir);
}

TEST_F(ReferenceCommand, AProcedureAgainstASyntheticReferenceIsNormalisedPerHandWithItsWindows) {
  const fs::path dir = scratch("procedure");
  // 260 s of the procedure: two full 2-minute windows per hand.
  const auto s =
      om("sim --scenario procedure --duration 260 --seed 4 --out '" + (dir / "s").string() + "'");
  ASSERT_EQ(s.exit_code, 0) << s.output;

  // The reference: 9 hands in 5 recordings; metric k of hand i is base_k · (1 + i) (shuffled), so
  // its median is base_k · 5 and its quartiles base_k · 3 and base_k · 7. Speed curves: hand i's
  // quantiles uniform on [0, 0.02 · (1 + i)] m/s.
  const std::array<double, 5> base = {1.0, 4.0, 0.1, 3.0, 10.0};
  const std::vector<int> order = {4, 0, 8, 2, 6, 1, 7, 3, 5};
  json recs = json::array();
  std::vector<double> pooled;
  for (std::size_t r = 0, i = 0; r < 5; ++r) {
    json hands = json::array();
    for (std::size_t h = 0; h < (r < 4 ? 2u : 1u); ++h, ++i) {
      const double f = 1.0 + order[i];
      std::vector<double> q(101);
      for (std::size_t k = 0; k <= 100; ++k) q[k] = 0.02 * f * static_cast<double>(k) / 100.0;
      pooled.insert(pooled.end(), q.begin(), q.end());
      hands.push_back(
          {{"side", h == 0 ? "left" : "right"},
           {"console_time_s", 600.0},
           {"metrics", {base[0] * f, base[1] * f, base[2] * f, base[3] * f, base[4] * f}},
           {"windows", json::array({{base[0], base[1], base[2], base[3], base[4]}})},
           {"hand_speed_quantiles_m_s", q},
           {"tip_speed_quantiles_m_s", q}});
    }
    recs.push_back({{"id", "rec " + std::to_string(r)},
                    {"episodes", {r}},
                    {"translation_scaling", 0.5},
                    {"hands", hands}});
  }
  const json ref = {{"format", "openmaster-reference"},
                    {"version", 1},
                    {"source", "synthetic"},
                    {"kind", "synthetic"},
                    {"window_s", 120.0},
                    {"notes", json::array()},
                    {"recordings", recs}};
  std::ofstream(dir / "ref.json") << ref.dump();

  const auto a =
      om("analyze '" + (dir / "s/session.mcap").string() + "' --reference '" +
         (dir / "ref.json").string() + "' --out '" + (dir / "an").string() + "' --quiet");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const json sum = load_json(dir / "an/summary.json");
  const json& cmp = sum["reference"];
  EXPECT_EQ(cmp["recordings"], 5);

  // The test's windows, from the recording.
  const an::SessionData data = an::read_session(dir / "s/session.mcap");
  ASSERT_EQ(data.hands.size(), 2u);
  const char* keys[5] = {"clutch_releases_per_min", "hand_recentring_mm", "manipulating_share",
                         "grip_movements_per_engaged_min", "handle_angular_speed_deg_s"};
  for (const an::HandData& hand : data.hands) {
    SCOPED_TRACE(hand.side);
    ASSERT_TRUE(cmp["hands"].contains(hand.side)) << cmp.dump(1).substr(0, 2000);
    const json& metrics = cmp["hands"][hand.side];
    ASSERT_EQ(metrics.size(), 5u);
    const auto windows = windows_of(hand, an::OperatorOptions{});
    ASSERT_EQ(windows.size(), 2u);
    for (std::size_t k = 0; k < 5; ++k) {
      const json& m = metrics[k];
      const double value = sum[hand.side]["operator"][keys[k]].get<double>();
      EXPECT_DOUBLE_EQ(m["value"].get<double>(), value);
      EXPECT_DOUBLE_EQ(m["median"].get<double>(), 5 * base[k]);
      EXPECT_DOUBLE_EQ(m["q1"].get<double>(), 3 * base[k]);
      EXPECT_DOUBLE_EQ(m["q3"].get<double>(), 7 * base[k]);
      EXPECT_NEAR(m["z_iqr"].get<double>(), (value - 5 * base[k]) / (4 * base[k]), 1e-12);
      EXPECT_EQ(m["reference_windows"]["n"], 9);
      const std::vector<double> w = {windows[0][k], windows[1][k]};
      const json& sw = m["session_windows"];
      EXPECT_EQ(sw["n"], 2);
      EXPECT_NEAR(sw["q1"].get<double>(), quantile(w, 0.25), 1e-9 * (1 + std::abs(w[0])));
      EXPECT_NEAR(sw["median"].get<double>(), quantile(w, 0.5), 1e-9 * (1 + std::abs(w[0])));
      EXPECT_NEAR(sw["q3"].get<double>(), quantile(w, 0.75), 1e-9 * (1 + std::abs(w[0])));
      EXPECT_NEAR(sw["z_q1_median_q3"][1].get<double>(),
                  (quantile(w, 0.5) - 5 * base[k]) / (4 * base[k]), 1e-9);
    }
  }
  // The pooled curve: the quantiles of every recording's quantiles.
  ASSERT_EQ(cmp["pooled_hand_speed_quantiles_m_s"].size(), 101u);
  for (std::size_t k = 0; k <= 100; k += 10) {
    EXPECT_NEAR(cmp["pooled_hand_speed_quantiles_m_s"][k].get<double>(),
                quantile(pooled, k / 100.0), 1e-12);
  }
  // The report: both hands' panels.
  std::ifstream in(dir / "an/report.html");
  const std::string html((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (const char* panel :
       {"Normalised metrics, right hand", "Normalised metrics, left hand",
        "Hand speed CDF against the reference (right)",
        "Hand speed CDF against the reference (left)",
        "Commanded tip speed CDF against the reference (right)",
        "Commanded tip speed CDF against the reference (left)", "2-min windows: q1"}) {
    EXPECT_NE(html.find(panel), std::string::npos) << panel;
  }
  fs::remove_all(dir);
}

}  // namespace
