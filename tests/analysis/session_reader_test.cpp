#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "analysis/report.hpp"
#include "analysis/session_reader.hpp"
#include "record/cdr.hpp"
#include "record/mcap_writer.hpp"
#include "record/ros_msgs.hpp"
#include "record/schema_catalogue.hpp"
#include "record/session_layout.hpp"
#include "record/session_msgs.hpp"

namespace openmaster::analysis {
namespace {

namespace fs = std::filesystem;
namespace ses = record::session;

// Writes a 20-s right-hand session: circle motion, follower lagging `lag_s`, one release.
fs::path write_session(const std::string& name, double lag_s, bool with_follower) {
  const fs::path path = fs::temp_directory_path() / ("openmaster_reader_" + name + ".mcap");
  record::SchemaCatalogue cat = record::SchemaCatalogue::standard();
  cat.load_directory("openmaster_msgs", OPENMASTER_SOURCE_DIR "/msg/msg");
  record::McapWriter w;
  record::McapWriterOptions opt;
  opt.chunk_size_bytes = 64 * 1024;
  w.open(path, opt);
  w.add_metadata(ses::kSessionMetadata,
                 {{"scenario", "bench"}, {"seed", "7"}, {"follower_lag_s", std::to_string(lag_s)}});
  const uint16_t ms =
      w.add_ros2_channel(ses::topic("right", ses::kMasterState), ses::kMasterState.type, cat);
  const uint16_t tt =
      w.add_ros2_channel(ses::topic("right", ses::kToolTarget), ses::kToolTarget.type, cat);
  const uint16_t fs_ch =
      w.add_ros2_channel(ses::topic("right", ses::kFollowerState), ses::kFollowerState.type, cat);
  const uint16_t tr = w.add_ros2_channel(ses::topic("right", ses::kTruth), ses::kTruth.type, cat);
  std::vector<uint8_t> buf;
  auto put = [&](uint16_t ch, uint32_t seq, int64_t t, const auto& msg) {
    buf.clear();
    record::CdrWriter cw(buf);
    using record::encode;
    using record::ros::encode;
    encode(cw, msg);
    cw.finish();
    w.write({ch, seq, static_cast<uint64_t>(t), static_cast<uint64_t>(t), buf});
  };
  for (int i = 0; i < 4000; ++i) {
    const int64_t t = i * 5'000'000LL;
    const double s = i * 0.005;
    const bool engaged = !(i >= 2000 && i < 2200);
    link::MasterState m;
    m.stamp_ns = t;
    m.seq = static_cast<uint32_t>(i);
    m.clutch = engaged ? 1 : 0;
    m.flags = link::master_flags::kAll;
    m.position_W_m = {0.1 * std::cos(s), 0.1 * std::sin(s), 0.3};
    m.grasp = 0.5;
    put(ms, m.seq, t, m);
    record::OperatorTruthMsg o;
    o.stamp_ns = t;
    o.set_segment(i < 2000 ? "circle" : "line");
    put(tr, m.seq, t, o);
    if (!with_follower) continue;
    link::ToolTarget target;
    target.stamp_ns = t + 1'000'000;
    target.source_stamp_ns = t;
    target.source_seq = m.seq;
    target.hold = false;
    target.tip_F_m = {0.03 * std::cos(s), 0.03 * std::sin(s), 0.1};
    put(tt, m.seq, target.stamp_ns, target);
    link::FollowerState f;
    f.stamp_ns = t;
    f.seq = m.seq;
    f.state = engaged ? link::AdapterState::kEngaged : link::AdapterState::kReleased;
    const double sl = s - lag_s;
    f.tip_F_m = {0.03 * std::cos(sl), 0.03 * std::sin(sl), 0.1};
    f.rcm_deviation_m = 2e-5;
    put(fs_ch, m.seq, t, f);
  }
  w.close();
  return path;
}

TEST(SessionReader, ReadsTheLayoutAndTheAnalysisFindsTheLag) {
  const fs::path path = write_session("full", 0.2, true);
  SessionFileInfo info;
  const SessionData data = read_session(path, &info);
  EXPECT_EQ(info.scenario, "bench");
  EXPECT_FALSE(info.truncated);
  ASSERT_EQ(data.hands.size(), 1U);
  const HandData& h = data.hands[0];
  EXPECT_EQ(h.side, "right");
  EXPECT_EQ(h.master.size(), 4000U);
  EXPECT_EQ(h.target.t_ns.size(), 4000U);
  EXPECT_EQ(h.follower.tip_F.size(), 4000U);
  ASSERT_EQ(h.segments.size(), 2U);
  EXPECT_EQ(h.segments[0].label, "circle");
  EXPECT_NEAR(data.true_follower_lag_s, 0.2, 1e-12);
  const SessionAnalysis a = analyze_session(data);
  EXPECT_NEAR(a.hands[0].tracking.delay_s, 0.199, 0.002);  // lag minus the 1 ms target stamp
  EXPECT_EQ(a.hands[0].releases.size(), 1U);
  fs::remove(path);
}

TEST(SessionReader, TruncatedFileIsReadAsFarAsItGoesAndSaysSo) {
  const fs::path path = write_session("trunc", 0.2, true);
  const auto size = fs::file_size(path);
  fs::resize_file(path, size * 6 / 10);
  SessionFileInfo info;
  const SessionData data = read_session(path, &info);
  EXPECT_TRUE(info.truncated);
  ASSERT_EQ(data.hands.size(), 1U);
  EXPECT_GT(data.hands[0].master.size(), 1000U);
  EXPECT_LT(data.hands[0].master.size(), 4000U);
  bool said = false;
  for (const auto& n : data.notes) said |= n.find("stopped early") != std::string::npos;
  EXPECT_TRUE(said);
  fs::remove(path);
}

TEST(SessionReader, NonMcapIsAClearError) {
  const fs::path path = fs::temp_directory_path() / "openmaster_reader_not.mcap";
  std::ofstream(path) << "this is not an MCAP file\n";
  try {
    (void)read_session(path);
    FAIL();
  } catch (const SessionReadError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos);
  }
  fs::remove(path);
}

TEST(SessionReader, RecordingWithoutFollowerChannelsSkipsThoseSections) {
  const fs::path path = write_session("nofollower", 0.2, false);
  const SessionData data = read_session(path);
  bool said = false;
  for (const auto& n : data.notes) said |= n.find("no follower channels") != std::string::npos;
  EXPECT_TRUE(said);
  const SessionAnalysis a = analyze_session(data);
  EXPECT_FALSE(a.hands[0].has_follower);
  EXPECT_TRUE(a.hands[0].has_master);
  fs::remove(path);
}

}  // namespace
}  // namespace openmaster::analysis
