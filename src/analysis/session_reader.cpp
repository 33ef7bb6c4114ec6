#include "analysis/session_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <new>

#include "record/cdr.hpp"
#include "record/mcap_reader.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_layout.hpp"
#include "record/session_msgs.hpp"

namespace openmaster::analysis {

namespace {

namespace ses = record::session;

enum class Kind { kIgnored, kMaster, kTarget, kReceived, kFollower, kWrist, kClutch, kTruth };

struct Route {
  std::size_t hand = 0;
  Kind kind = Kind::kIgnored;
};

// Room for n samples in the series that messages of `kind` fill.
void reserve_series(HandData& hand, Kind kind, std::size_t n) {
  switch (kind) {
    case Kind::kMaster:
      hand.master.reserve(n);
      break;
    case Kind::kTarget:
      hand.target.reserve(n);
      break;
    case Kind::kReceived:
      hand.received.reserve(n);
      break;
    case Kind::kFollower:
      hand.follower.reserve(n);
      break;
    case Kind::kWrist:
      hand.wrist.reserve(n);
      break;
    case Kind::kTruth:
      hand.truth_hand_W.reserve(n);
      break;
    case Kind::kClutch:  // pedal transitions only: a handful
    case Kind::kIgnored:
      break;
  }
}

template <typename Msg>
bool decode_cdr(std::span<const uint8_t> data, Msg& out) {
  record::CdrReader r(data);
  using record::decode;
  using record::ros::decode;
  return decode(r, out) && r.ok();
}

}  // namespace

SessionData read_session(const std::filesystem::path& path, SessionFileInfo* info) {
  record::McapReader reader;
  const record::McapStatus st = reader.open(path);
  if (!st.ok() &&
      (st.error == record::McapError::kIoError || st.error == record::McapError::kNotMcap)) {
    throw SessionReadError(
        fmt::format("{}: {} ({})", path.string(), record::mcap_error_name(st.error), st.message));
  }
  SessionData data;
  if (!st.ok()) data.notes.push_back(fmt::format("recording problem: {}", st.message));
  for (const auto& m : reader.metadata()) {
    if (m.name != ses::kSessionMetadata) continue;
    const auto get = [&](const char* key) {
      const auto it = m.metadata.find(key);
      return it == m.metadata.end() ? std::string() : it->second;
    };
    if (!get("follower_lag_s").empty()) data.true_follower_lag_s = std::stod(get("follower_lag_s"));
    if (info != nullptr) {
      info->scenario = get("scenario");
      info->seed = get("seed");
    }
  }

  // Hands in a fixed order (right, then left), whichever channels exist.
  std::map<std::string, std::size_t, std::less<>> hand_index;
  for (const char* side : {"right", "left"}) {
    for (const auto& [id, ch] : reader.channels()) {
      std::string_view s, suffix;
      if (ses::split_topic(ch.topic, s, suffix) && s == side) {
        hand_index[side] = data.hands.size();
        data.hands.emplace_back();
        data.hands.back().side = side;
        break;
      }
    }
  }
  std::map<uint16_t, Route> routes;
  for (const auto& [id, ch] : reader.channels()) {
    std::string_view side, suffix;
    if (!ses::split_topic(ch.topic, side, suffix)) continue;
    Route r{hand_index.find(side)->second, Kind::kIgnored};
    if (suffix == ses::kMasterState.suffix) r.kind = Kind::kMaster;
    if (suffix == ses::kToolTarget.suffix) r.kind = Kind::kTarget;
    if (suffix == ses::kTiming.suffix) r.kind = Kind::kReceived;
    if (suffix == ses::kFollowerState.suffix) r.kind = Kind::kFollower;
    if (suffix == ses::kWrist.suffix) r.kind = Kind::kWrist;
    if (suffix == ses::kClutch.suffix) r.kind = Kind::kClutch;
    if (suffix == ses::kTruth.suffix) r.kind = Kind::kTruth;
    routes[id] = r;
  }
  // With a summary, every series is allocated once at its recorded size (growing by doubling
  // would hold up to twice the data, three times while moving). A truncated file grows. The
  // counts are the file's word: bounded by what the file could hold, and a count that cannot be
  // allocated only means growing as it reads.
  if (reader.has_summary()) {
    const record::McapStatistics& stats = reader.statistics();
    for (const auto& [id, r] : routes) {
      const auto c = stats.channel_message_counts.find(id);
      if (c == stats.channel_message_counts.end()) continue;
      const auto n = static_cast<std::size_t>(
          std::min<uint64_t>({c->second, stats.message_count, reader.file_size() / 4}));
      try {
        reserve_series(data.hands[r.hand], r.kind, n);
      } catch (const std::bad_alloc&) {
      }
    }
  }

  uint64_t undecodable = 0;
  const record::McapScanReport report =
      reader.read_messages([&](const record::McapMessageView& msg) {
        const auto it = routes.find(msg.channel_id);
        if (it == routes.end()) return;
        HandData& hand = data.hands[it->second.hand];
        switch (it->second.kind) {
          case Kind::kIgnored:
            break;
          case Kind::kMaster: {
            link::MasterState s;
            if (!decode_cdr(msg.data, s)) {
              ++undecodable;
              return;
            }
            auto& m = hand.master;
            m.t_ns.push_back(s.stamp_ns);
            m.publish_ns.push_back(static_cast<int64_t>(msg.publish_time_ns));
            m.seq.push_back(s.seq);
            m.p_W_m.emplace_back(s.position_W_m[0], s.position_W_m[1], s.position_W_m[2]);
            m.q_W.emplace_back(s.orientation_W_xyzw[3], s.orientation_W_xyzw[0],
                               s.orientation_W_xyzw[1], s.orientation_W_xyzw[2]);
            m.grasp.push_back(s.grasp);
            m.engaged.push_back(s.clutch);
            m.flags.push_back(s.flags);
            break;
          }
          case Kind::kTarget: {
            link::ToolTarget t;
            if (!decode_cdr(msg.data, t)) {
              ++undecodable;
              return;
            }
            auto& tg = hand.target;
            tg.t_ns.push_back(t.stamp_ns);
            tg.source_stamp_ns.push_back(t.source_stamp_ns);
            tg.source_seq.push_back(t.source_seq);
            tg.hold.push_back(t.hold ? 1 : 0);
            tg.tip_F.push(t.stamp_ns, Eigen::Vector3d(t.tip_F_m[0], t.tip_F_m[1], t.tip_F_m[2]));
            tg.roll_rad.push_back(t.roll_rad);
            break;
          }
          case Kind::kReceived: {
            record::TimingMsg t;
            if (!decode_cdr(msg.data, t)) {
              ++undecodable;
              return;
            }
            auto& rx = hand.received;
            rx.received_ns.push_back(t.received_ns);
            rx.published_ns.push_back(t.published_ns);
            rx.seq.push_back(t.seq);
            break;
          }
          case Kind::kFollower: {
            link::FollowerState f;
            if (!decode_cdr(msg.data, f)) {
              ++undecodable;
              return;
            }
            auto& fs = hand.follower;
            fs.tip_F.push(f.stamp_ns, Eigen::Vector3d(f.tip_F_m[0], f.tip_F_m[1], f.tip_F_m[2]));
            fs.roll_rad.push_back(f.roll_rad);
            fs.rcm_deviation_m.push_back(f.rcm_deviation_m);
            fs.adapter_state.push_back(static_cast<uint8_t>(f.state));
            fs.reason.push_back(static_cast<uint8_t>(f.reason));
            break;
          }
          case Kind::kWrist: {
            record::WristStateMsg w;
            if (!decode_cdr(msg.data, w)) {
              ++undecodable;
              return;
            }
            auto& ws = hand.wrist;
            ws.t_ns.push_back(w.stamp_ns);
            ws.current_a.emplace_back(w.current_command_a[0], w.current_command_a[1]);
            ws.temperature_c.emplace_back(w.temperature_reported_c[0], w.temperature_reported_c[1]);
            ws.copper_loss_w.emplace_back(w.copper_loss_w[0], w.copper_loss_w[1]);
            ws.protection.push_back(w.protection);
            break;
          }
          case Kind::kClutch: {
            record::ClutchStateMsg c;
            if (!decode_cdr(msg.data, c)) {
              ++undecodable;
              return;
            }
            auto& p = hand.pedal;
            const uint8_t level = c.pedal_pressed ? 1 : 0;
            if (p.pressed.empty() || p.pressed.back() != level) {
              p.t_ns.push_back(c.stamp_ns);
              p.pressed.push_back(level);
            }
            break;
          }
          case Kind::kTruth: {
            record::OperatorTruthMsg o;
            if (!decode_cdr(msg.data, o)) {
              ++undecodable;
              return;
            }
            hand.truth_hand_W.push(
                o.stamp_ns,
                Eigen::Vector3d(o.hand_position_m[0], o.hand_position_m[1], o.hand_position_m[2]));
            const std::string label(o.segment_view());
            if (hand.segments.empty() || hand.segments.back().label != label) {
              hand.segments.push_back({label, o.stamp_ns, o.stamp_ns});
            } else {
              hand.segments.back().t_end_ns = o.stamp_ns;
            }
            break;
          }
        }
      });
  if (!report.status.ok()) {
    data.notes.push_back(fmt::format("read stopped early: {} — analysing the {} messages before it",
                                     report.status.message, report.messages));
  }
  if (report.bad_chunks > 0) {
    data.notes.push_back(
        fmt::format("{} chunk(s) skipped (CRC or format errors)", report.bad_chunks));
  }
  if (undecodable > 0)
    data.notes.push_back(fmt::format("{} message(s) could not be decoded", undecodable));
  // Keep only motion segments that say something (idle stretches are not motions).
  for (auto& hand : data.hands) {
    std::vector<Segment> kept;
    for (auto& s : hand.segments) {
      if (s.label != "idle" && s.label != "clutch" && s.t_end_ns > s.t_begin_ns) kept.push_back(s);
    }
    hand.segments = std::move(kept);
    if (!hand.has_follower())
      data.notes.push_back(hand.side + " hand: no follower channels, tracking not analysed");
    if (!hand.has_master()) data.notes.push_back(hand.side + " hand: no master-state channel");
  }
  if (data.hands.empty()) data.notes.push_back("no OpenMaster channels in this recording");
  if (info != nullptr) {
    info->messages = report.messages;
    info->channels = reader.channels().size();
    info->truncated = !report.status.ok() || !report.reached_data_end;
  }
  return data;
}

}  // namespace openmaster::analysis
