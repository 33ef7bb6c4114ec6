// `analyze` reads a recording with SessionStream (one hand's series in memory, the others in a
// temporary file in blocks) and renders the report hand by hand: the analysis, summary and report
// must be those of read_session + analyze_session + render_html, to the byte, for a two-hand
// session long enough that the later hand's series cross many spill blocks and many chunks, and
// for a truncated copy of it. The angle tracking without 3-vectors must give the 3-vector result
// exactly.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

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

// `seconds` of both hands: 200 Hz master states, targets, timing, wrist and operator truth, a
// 500 Hz follower lagging 80 ms (right) / 120 ms (left), a release every 7 s, segments.
fs::path write_two_hands(const std::string& name, double seconds) {
  const fs::path path = fs::temp_directory_path() / ("openmaster_stream_" + name + ".mcap");
  record::SchemaCatalogue cat = record::SchemaCatalogue::standard();
  cat.load_directory("openmaster_msgs", OPENMASTER_SOURCE_DIR "/msg/msg");
  record::McapWriterOptions opt;
  opt.chunk_size_bytes = 64 * 1024;
  record::McapWriter w;
  w.open(path, opt);
  w.add_metadata(ses::kSessionMetadata, {{"scenario", "test"}, {"seed", "1"}});
  struct Ids {
    uint16_t ms, tt, fs, ti, wr, tr;
  };
  std::vector<Ids> ids;
  for (const char* side : {"right", "left"}) {
    auto ch = [&](const ses::ChannelSpec& spec) {
      return w.add_ros2_channel(ses::topic(side, spec), spec.type, cat);
    };
    ids.push_back({ch(ses::kMasterState), ch(ses::kToolTarget), ch(ses::kFollowerState),
                   ch(ses::kTiming), ch(ses::kWrist), ch(ses::kTruth)});
  }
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
  auto tip = [](double s, double phase) {
    return std::array<double, 3>{0.03 * std::cos(0.7 * s + phase), 0.02 * std::sin(1.1 * s),
                                 0.1 + 0.01 * std::sin(0.3 * s)};
  };
  const auto steps = static_cast<int>(seconds * 1000);
  for (int ms = 0; ms < steps; ++ms) {
    const int64_t t = ms * 1'000'000LL;
    const double s = ms * 1e-3;
    for (std::size_t h = 0; h < 2; ++h) {
      const double phase = 0.5 * static_cast<double>(h);
      const double lag = h == 0 ? 0.08 : 0.12;
      if (ms % 2 == 0) {  // 500 Hz follower
        link::FollowerState f;
        f.stamp_ns = t;
        f.seq = static_cast<uint32_t>(ms / 2);
        f.state = link::AdapterState::kEngaged;
        f.tip_F_m = tip(s - lag, phase);
        f.roll_rad = 0.4 * std::sin(0.9 * (s - lag));
        f.rcm_deviation_m = 1e-5 * (1 + std::sin(0.01 * ms));
        put(ids[h].fs, f.seq, t, f);
      }
      if (ms % 5 != 0) continue;  // 200 Hz streams
      const auto i = static_cast<uint32_t>(ms / 5);
      const bool engaged = ms % 7000 > 600;
      link::MasterState m;
      m.stamp_ns = t;
      m.seq = i;
      m.clutch = engaged ? 1 : 0;
      m.flags = link::master_flags::kAll;
      m.position_W_m = {0.1 * std::cos(s + phase), 0.1 * std::sin(s), 0.3};
      m.grasp = 0.5 + 0.4 * std::sin(2 * s);
      put(ids[h].ms, i, t, m);
      link::ToolTarget target;
      target.stamp_ns = t + 1'000'000;
      target.source_stamp_ns = t;
      target.source_seq = i;
      target.hold = !engaged;
      target.tip_F_m = tip(s, phase);
      target.roll_rad = 0.4 * std::sin(0.9 * s);
      put(ids[h].tt, i, target.stamp_ns, target);
      record::TimingMsg tm;
      tm.seq = i;
      tm.sampled_ns = t;
      tm.published_ns = t;
      tm.received_ns = t + 200'000;
      put(ids[h].ti, i, t, tm);
      record::WristStateMsg wr;
      wr.stamp_ns = t;
      wr.current_command_a = {0.1 * std::sin(s), 0.02};
      wr.temperature_reported_c = {30 + 0.001 * s, 31};
      wr.copper_loss_w = {0.01, 0.02};
      put(ids[h].wr, i, t, wr);
      record::OperatorTruthMsg o;
      o.stamp_ns = t;
      o.set_segment(!engaged ? "clutch" : (ms / 7000) % 2 == 0 ? "circle" : "line");
      put(ids[h].tr, i, t, o);
    }
  }
  w.close();
  return path;
}

// What `analyze` writes, computed both ways.
void expect_stream_equals_whole(const fs::path& path) {
  SessionFileInfo whole_info;
  const SessionData whole = read_session(path, &whole_info);
  const SessionAnalysis expected = analyze_session(whole);
  const std::string expected_json = to_json(expected).dump(2);
  const std::string expected_html = render_html(expected, whole, "t");

  SessionFileInfo info;
  SessionStream stream(path, &info);
  EXPECT_EQ(stream.session().notes, whole.notes);
  SessionAnalysis got;
  got.notes = stream.session().notes;
  got.true_follower_lag_s = stream.session().true_follower_lag_s;
  std::vector<std::string> sections;
  ASSERT_EQ(stream.session().hands.size(), whole.hands.size());
  for (std::size_t h = stream.session().hands.size(); h-- > 0;) {  // any order
    const HandData hand = stream.take_hand(h);
    EXPECT_EQ(hand.master.size(), whole.hands[h].master.size());
    EXPECT_EQ(hand.follower.tip_F.t_ns, whole.hands[h].follower.tip_F.t_ns);
    EXPECT_EQ(hand.follower.tip_F.p_m, whole.hands[h].follower.tip_F.p_m);
    EXPECT_EQ(hand.target.source_stamp_ns, whole.hands[h].target.source_stamp_ns);
    EXPECT_EQ(hand.wrist.temperature_c, whole.hands[h].wrist.temperature_c);
    got.hands.insert(got.hands.begin(), analyze_hand(hand));
    sections.insert(sections.begin(), render_hand_html(got.hands.front(), hand));
  }
  EXPECT_THROW(stream.take_hand(0), std::logic_error);
  EXPECT_EQ(info.messages, whole_info.messages);
  EXPECT_EQ(info.truncated, whole_info.truncated);
  EXPECT_EQ(to_json(got).dump(2), expected_json);
  EXPECT_EQ(assemble_html(got, sections, "t"), expected_html);

  // As `analyze` takes them: in order, each hand into the buffers of the one before.
  SessionStream again(path);
  SessionAnalysis reused;
  reused.notes = again.session().notes;
  reused.true_follower_lag_s = again.session().true_follower_lag_s;
  std::vector<std::string> reused_sections;
  HandData hand;
  for (std::size_t h = 0; h < again.session().hands.size(); ++h) {
    const void* before = hand.follower.tip_F.p_m.data();
    const std::size_t room = hand.follower.tip_F.p_m.capacity();
    again.take_hand(h, hand);
    if (h > 0 && hand.follower.tip_F.p_m.size() <= room) {
      EXPECT_EQ(hand.follower.tip_F.p_m.data(), before) << "hand " << h << ": buffer not reused";
    }
    EXPECT_EQ(hand.side, whole.hands[h].side);
    EXPECT_EQ(hand.follower.tip_F.p_m, whole.hands[h].follower.tip_F.p_m);
    EXPECT_EQ(hand.master.q_W, whole.hands[h].master.q_W);
    reused.hands.push_back(analyze_hand(hand));
    reused_sections.push_back(render_hand_html(reused.hands.back(), hand));
  }
  EXPECT_EQ(to_json(reused).dump(2), expected_json);
  EXPECT_EQ(assemble_html(reused, reused_sections, "t"), expected_html);
}

TEST(SessionStream, AnalysisAndReportAreThoseOfTheWholeSession) {
  const fs::path path = write_two_hands("whole", 40.0);  // 68k messages a hand: 4+ spill blocks
  {
    const SessionData d = read_session(path);
    ASSERT_EQ(d.hands.size(), 2U);
    ASSERT_GT(d.hands[1].master.size(), 16384U / 4);
    const SessionAnalysis a = analyze_session(d);
    EXPECT_NEAR(a.hands[0].tracking.delay_s, 0.079, 0.003);
    EXPECT_NEAR(a.hands[1].tracking.delay_s, 0.119, 0.003);
    EXPECT_GT(a.hands[1].releases.size(), 3U);
  }
  expect_stream_equals_whole(path);
  // Cut mid-file: the notes say so, and the stream still matches.
  const auto size = fs::file_size(path);
  fs::resize_file(path, size * 55 / 100);
  expect_stream_equals_whole(path);
  fs::remove(path);
}

TEST(AngleTracking, EqualsTrackingTheAngleAsAThreeVector) {
  Trajectory c3, m3;
  std::vector<int64_t> ct, mt;
  std::vector<double> cr, mr;
  for (int i = 0; i < 4000; ++i) {
    const int64_t t = i * 5'000'000LL;
    const double r = 0.6 * std::sin(i * 0.004) + (i % 700 < 100 ? 0.0 : 1e-3 * (i % 3));
    c3.push(t, Eigen::Vector3d(r, 0, 0));
    ct.push_back(t);
    cr.push_back(r);
  }
  for (int i = 0; i < 10000; ++i) {
    const int64_t t = i * 2'000'000LL + 700'000;
    const double r = 0.6 * std::sin((i * 0.002 - 0.137) * 0.8) - 2e-4;
    m3.push(t, Eigen::Vector3d(r, 0, 0));
    mt.push_back(t);
    mr.push_back(r);
  }
  TrackingOptions o;
  o.min_speed_m_s = 0.05;
  const TrackingResult a = analyze_tracking(c3, m3, o);
  const TrackingResult b = analyze_angle_tracking({ct, cr}, {mt, mr}, o);
  EXPECT_EQ(a.delay_s, b.delay_s);
  EXPECT_EQ(a.raw.mean, b.raw.mean);
  EXPECT_EQ(a.raw.p95, b.raw.p95);
  EXPECT_EQ(a.aligned.mean, b.aligned.mean);
  EXPECT_EQ(a.aligned.max, b.aligned.max);
  EXPECT_EQ(a.aligned.count, b.aligned.count);
  EXPECT_GT(a.aligned.count, 1000U);
}

}  // namespace
}  // namespace openmaster::analysis
