// `openmaster sim --inject SPEC` end to end: link faults injected between the console's
// MasterState output and the adapters give their specified response in a whole session, every
// master state is accounted for, the recording loses nothing, and a session with faults is
// deterministic for its seed.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "analysis/session_reader.hpp"
#include "app_test_support.hpp"
#include "link/messages.hpp"

namespace openmaster {
namespace {

namespace fs = std::filesystem;
using app_test::digests;
using app_test::load;
using app_test::Result;
using app_test::run;

fs::path fresh_dir(const std::string& name) {
  return app_test::fresh_dir("openmaster_injecttest", name);
}

constexpr auto kFault = static_cast<uint8_t>(link::AdapterState::kFault);
constexpr auto kEngaged = static_cast<uint8_t>(link::AdapterState::kEngaged);

// Index of the first follower sample at or after t (size() when none).
std::size_t at_or_after(const analysis::FollowerSeries& f, int64_t t) {
  std::size_t i = 0;
  while (i < f.tip_F.size() && f.tip_F.t_ns[i] < t) ++i;
  return i;
}

// A loss burst of 30 samples (150 ms) every 2.5 s in a clutch-trial session: the follower holds
// within the staleness window with reason "stale", then refuses to follow ("needs re-engage")
// while the pedal is still pressed, follows again only after a release and a new press, and the
// target never jumps.
TEST(SimInject, LossBurstHoldsRequiresReengagementAndLosesNothingFromTheRecording) {
  const fs::path out = fresh_dir("burst");
  const Result r = run(std::string(OPENMASTER_EXE) +
                       " sim --scenario clutch --duration 13 --seed 3 --inject burst=30@2.5s"
                       " --out '" +
                       out.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json s = load(out / "summary.json");
  EXPECT_EQ(s["recording"]["dropped"], 0);
  EXPECT_EQ(s["recording"]["read_back"], s["recording"]["messages"]);
  EXPECT_NE(s["link"]["inject"].get<std::string>().find("burst=30@2500000000ns"), std::string::npos)
      << s["link"]["inject"];
  const auto& f = s["link"]["fault"];
  // Bursts at 2.5, 5, 7.5, 10 and 12.5 s of the 13 s session, 30 samples each, both hands.
  EXPECT_EQ(f["lost_burst"], 5 * 30 * 2) << f.dump();
  EXPECT_EQ(f["lost"], f["lost_burst"]);
  // The analysis accounts packets on both sides of the fault stage: the console published every
  // sample, the follower side received all but the bursts (5 gaps of 30 samples, 150 ms each).
  for (const char* side : {"right", "left"}) {
    SCOPED_TRACE(side);
    const auto& t = s[side]["timing"];
    EXPECT_EQ(t["master_state"]["lost"], 0) << t.dump();
    EXPECT_EQ(t["master_state"]["gaps_over_20ms"], 0);
    EXPECT_EQ(t["master_state_received"]["lost"], 5 * 30) << t.dump();
    EXPECT_EQ(t["master_state_received"]["gaps_over_20ms"], 5);
    EXPECT_NEAR(t["master_state_received"]["largest_gap_ms"].get<double>(), 155.0, 0.5);
    EXPECT_EQ(t["master_state_received"]["duplicated"], 0);
  }
  EXPECT_NE(r.output.find("timing received     largest gap 155.0 ms   gaps>20ms 5   lost 150"),
            std::string::npos)
      << r.output;

  analysis::SessionFileInfo info;
  const analysis::SessionData d = analysis::read_session(out / "session.mcap", &info);
  ASSERT_EQ(d.hands.size(), 2u);
  EXPECT_FALSE(info.truncated);
  // Every master state recorded on the console side either reached the adapter (a target
  // record) or was lost in the stage or is still in flight.
  const uint64_t recorded_master = d.hands[0].master.size() + d.hands[1].master.size();
  const uint64_t reached = d.hands[0].target.t_ns.size() + d.hands[1].target.t_ns.size();
  const uint64_t channel_in_flight =
      s["link"]["published"].get<uint64_t>() - s["link"]["delivered"].get<uint64_t>();
  EXPECT_EQ(recorded_master, s["link"]["published"].get<uint64_t>());
  EXPECT_EQ(recorded_master, reached + f["lost"].get<uint64_t>() + f["in_flight"].get<uint64_t>() +
                                 channel_in_flight);

  for (const auto& h : d.hands) {
    SCOPED_TRACE(h.side);
    const auto& m = h.master;
    const auto& fo = h.follower;
    ASSERT_GT(m.size(), 2000u);
    // The first lost seq: the first master sample that has no target record.
    std::size_t ti = 0, gap = 0;
    for (std::size_t i = 0; i < m.size(); ++i) {
      while (ti < h.target.source_seq.size() && h.target.source_seq[ti] < m.seq[i]) ++ti;
      if (ti >= h.target.source_seq.size() || h.target.source_seq[ti] != m.seq[i]) {
        gap = i;
        break;
      }
    }
    ASSERT_GT(gap, 0u);
    const int64_t t_last_rx = m.t_ns[gap - 1];
    EXPECT_NEAR(static_cast<double>(m.t_ns[gap] - m.t_ns[0]) * 1e-9, 2.5, 0.006);
    ASSERT_TRUE(m.engaged[gap]) << "the burst is meant to hit an engaged hand";
    std::size_t k = at_or_after(fo, t_last_rx);
    ASSERT_LT(k, fo.adapter_state.size());
    EXPECT_EQ(fo.adapter_state[k], kEngaged);
    while (k < fo.adapter_state.size() && fo.adapter_state[k] != kFault) ++k;
    ASSERT_LT(k, fo.adapter_state.size());
    const double hold_ms = static_cast<double>(fo.tip_F.t_ns[k] - t_last_rx) * 1e-6;
    std::printf("%s: burst at %.3f s, hold after %.1f ms (reason %s)\n", h.side.c_str(),
                static_cast<double>(m.t_ns[gap] - m.t_ns[0]) * 1e-9, hold_ms,
                link::hold_reason_name(static_cast<link::HoldReason>(fo.reason[k])));
    EXPECT_LE(hold_ms, 21.0);  // 18 ms staleness window + 1 kHz tick + 500 Hz recording
    EXPECT_EQ(fo.reason[k], static_cast<uint8_t>(link::HoldReason::kStale));
    // Pedal release and the next press after the burst (clutch bit of the master stream).
    std::size_t rel = gap;
    while (rel < m.size() && m.engaged[rel]) ++rel;
    ASSERT_LT(rel, m.size());
    std::size_t press = rel;
    while (press < m.size() && !m.engaged[press]) ++press;
    ASSERT_LT(press, m.size());
    // Between the fault and the release: never engaged, and "needs re-engage" is recorded.
    bool needs_reengage = false, engaged_early = false;
    const std::size_t k_rel = at_or_after(fo, m.t_ns[rel]);
    for (std::size_t j = k; j < k_rel; ++j) {
      needs_reengage =
          needs_reengage || fo.reason[j] == static_cast<uint8_t>(link::HoldReason::kNeedsReengage);
      engaged_early = engaged_early || fo.adapter_state[j] == kEngaged;
    }
    EXPECT_TRUE(needs_reengage);
    EXPECT_FALSE(engaged_early) << "the follower resumed without a release and a new press";
    // After the new press it follows again (within 100 ms).
    bool reengaged = false;
    for (std::size_t j = at_or_after(fo, m.t_ns[press]);
         j < fo.adapter_state.size() && fo.tip_F.t_ns[j] < m.t_ns[press] + 100'000'000; ++j) {
      reengaged = reengaged || fo.adapter_state[j] == kEngaged;
    }
    EXPECT_TRUE(reengaged);
    // No jump into a following target: every target the follower is asked to follow (hold
    // cleared) is within 1 mm of the previous target, including the first one after a
    // re-engagement, which starts at the held tip (200 Hz; the hand moves well under 0.2 m/s).
    // Entering a hold moves the target back to the measured tip (the follower stops there).
    double max_step_mm = 0.0, max_tip_step_mm = 0.0;
    for (std::size_t j = 1; j < h.target.tip_F.size(); ++j) {
      if (h.target.hold[j]) continue;
      max_step_mm =
          std::max(max_step_mm, 1e3 * (h.target.tip_F.p_m[j] - h.target.tip_F.p_m[j - 1]).norm());
    }
    for (std::size_t j = 1; j < fo.tip_F.size(); ++j) {
      max_tip_step_mm =
          std::max(max_tip_step_mm, 1e3 * (fo.tip_F.p_m[j] - fo.tip_F.p_m[j - 1]).norm());
    }
    std::printf("%s: largest step into a following target %.3f mm, of the measured tip %.3f mm\n",
                h.side.c_str(), max_step_mm, max_tip_step_mm);
    EXPECT_LT(max_tip_step_mm, 0.5);
    EXPECT_LT(max_step_mm, 1.0);
  }
  fs::remove_all(out);
}

// Random loss, duplication, reordering, corruption and jitter: the same seed gives the same
// recording byte for byte, every pushed sample is accounted for, and a bad spec is refused
// with the item named.
TEST(SimInject, MixedFaultsAreDeterministicForASeedAndAccounted) {
  const std::string spec = "loss=0.05,dup=0.02,reorder=0.02,corrupt=0.02,jitter=3ms,seed=9";
  std::array<std::string, 2> dig;
  for (int i = 0; i < 2; ++i) {
    const fs::path out = fresh_dir("mixed" + std::to_string(i));
    const Result r =
        run(std::string(OPENMASTER_EXE) + " sim --scenario bench --duration 4 --seed 5 --inject '" +
            spec + "' --out '" + out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const nlohmann::json s = load(out / "summary.json");
    const auto& f = s["link"]["fault"];
    EXPECT_GT(f["lost_random"].get<uint64_t>(), 0u);
    EXPECT_GT(f["duplicated"].get<uint64_t>(), 0u);
    EXPECT_GT(f["reordered"].get<uint64_t>(), 0u);
    EXPECT_GT(f["corrupted"].get<uint64_t>(), 0u);
    EXPECT_EQ(
        f["pushed"].get<uint64_t>() + f["duplicated"].get<uint64_t>(),
        f["delivered"].get<uint64_t>() + f["lost"].get<uint64_t>() + f["in_flight"].get<uint64_t>())
        << f.dump();
    EXPECT_EQ(s["recording"]["dropped"], 0);
    EXPECT_EQ(s["recording"]["read_back"], s["recording"]["messages"]);
    dig[static_cast<std::size_t>(i)] = digests(out / "session.mcap");
    fs::remove_all(out);
  }
  EXPECT_FALSE(dig[0].empty());
  EXPECT_EQ(dig[0], dig[1]);

  const Result bad = run(std::string(OPENMASTER_EXE) +
                         " sim --duration 1 --inject 'loss=2' --out " + fresh_dir("bad").string());
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("loss"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace openmaster
