#include "analysis/session_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <new>
#include <stdexcept>
#include <type_traits>

#include "record/cdr.hpp"
#include "record/mcap_reader.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_layout.hpp"
#include "record/session_msgs.hpp"

namespace openmaster::analysis {

namespace {

namespace ses = record::session;

enum class Kind {
  kIgnored,
  kMaster,
  kTarget,
  kReceived,
  kFollower,
  kWrist,
  kClutch,
  kTruth,
  // The practice scene's (into SessionData::practice; Route::hand = the arm's index there).
  kInstrument,
  kSceneObjects,
  kSceneTissue,
};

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
    case Kind::kInstrument:  // into SessionData::practice
    case Kind::kSceneObjects:
    case Kind::kSceneTissue:
      break;
  }
}

using record::decode_cdr;

// Every series of a hand that grows with the recording, by a fixed index (the spill file's blocks
// name them by it). Segments and pedal edges are a handful and stay in memory.
template <typename Fn>
void for_each_series(HandData& h, Fn&& fn) {
  fn(0, h.master.t_ns);
  fn(1, h.master.publish_ns);
  fn(2, h.master.seq);
  fn(3, h.master.p_W_m);
  fn(4, h.master.q_W);
  fn(5, h.master.grasp);
  fn(6, h.master.engaged);
  fn(7, h.master.flags);
  fn(8, h.target.t_ns);
  fn(9, h.target.source_stamp_ns);
  fn(10, h.target.source_seq);
  fn(11, h.target.hold);
  fn(12, h.target.tip_F.t_ns);
  fn(13, h.target.tip_F.p_m);
  fn(14, h.target.roll_rad);
  fn(15, h.received.received_ns);
  fn(16, h.received.published_ns);
  fn(17, h.received.seq);
  fn(18, h.follower.tip_F.t_ns);
  fn(19, h.follower.tip_F.p_m);
  fn(20, h.follower.roll_rad);
  fn(21, h.follower.rcm_deviation_m);
  fn(22, h.follower.adapter_state);
  fn(23, h.follower.reason);
  fn(24, h.wrist.t_ns);
  fn(25, h.wrist.current_a);
  fn(26, h.wrist.temperature_c);
  fn(27, h.wrist.copper_loss_w);
  fn(28, h.wrist.protection);
  fn(29, h.truth_hand_W.t_ns);
  fn(30, h.truth_hand_W.p_m);
}
constexpr std::size_t kSeries = 31;
using SeriesCounts = std::array<uint64_t, kSeries>;

// The series of the hands after the first, moved into an anonymous temporary file in blocks as
// they are read, and read back one hand at a time (so only one hand's series are in memory).
// Block: hand u8, series u8, count u64, then count elements as they lie in memory.
class SpillFile {
 public:
  SpillFile() : file_(std::tmpfile()) {
    if (file_ == nullptr) {
      throw SessionReadError(std::string("cannot create a temporary file for the series: ") +
                             std::strerror(errno));
    }
  }
  ~SpillFile() { std::fclose(file_); }
  SpillFile(const SpillFile&) = delete;
  SpillFile& operator=(const SpillFile&) = delete;

  // Writes every non-empty series of `hand` as a block and empties it (keeping its capacity).
  void put(std::size_t index, HandData& hand) {
    for_each_series(hand, [&](std::size_t series, auto& v) {
      if (v.empty()) return;
      const uint8_t head[2] = {static_cast<uint8_t>(index), static_cast<uint8_t>(series)};
      const uint64_t count = v.size();
      write(head, sizeof head);
      write(&count, sizeof count);
      write(v.data(), count * sizeof(v[0]));
      counts_[index][series] += count;
      v.clear();
    });
  }
  [[nodiscard]] SeriesCounts counts(std::size_t index) const {
    const auto it = counts_.find(index);
    return it == counts_.end() ? SeriesCounts{} : it->second;
  }
  // Appends the blocks of `index` to the series of `hand`, in the order they were written.
  void load(std::size_t index, HandData& hand) {
    const SeriesCounts n = counts(index);
    for_each_series(hand, [&](std::size_t series, auto& v) { v.reserve(v.size() + n[series]); });
    std::fflush(file_);
    std::rewind(file_);
    uint8_t head[2];
    uint64_t count = 0;
    while (std::fread(head, sizeof head, 1, file_) == 1) {
      read(&count, sizeof count);
      bool taken = false;
      for_each_series(hand, [&](std::size_t series, auto& v) {
        if (head[0] != index || head[1] != series) return;
        const std::size_t old = v.size();
        v.resize(old + count);
        read(v.data() + old, count * sizeof(v[0]));
        taken = true;
      });
      if (!taken && count > 0) skip_block(head[1], count, hand);
    }
    std::fseek(file_, 0, SEEK_END);
  }

 private:
  void write(const void* p, std::size_t n) {
    if (n > 0 && std::fwrite(p, 1, n, file_) != n) {
      throw SessionReadError(std::string("cannot write the series' temporary file: ") +
                             std::strerror(errno));
    }
  }
  void read(void* p, std::size_t n) {
    if (n > 0 && std::fread(p, 1, n, file_) != n) {
      throw SessionReadError("the series' temporary file ends early");
    }
  }
  // Skips a block of another hand (its element size is that of the same series here).
  void skip_block(uint8_t series, uint64_t count, HandData& any) {
    for_each_series(any, [&](std::size_t s, auto& v) {
      if (s == series) std::fseek(file_, static_cast<long>(count * sizeof(v[0])), SEEK_CUR);
    });
  }

  std::FILE* file_;
  std::map<std::size_t, SeriesCounts> counts_;
};

// Appends one message of `kind` to `hand`; false when its payload does not decode. With
// `analysis_only`, what the analysis never reads is not kept (operator-truth positions, the
// received publication stamps, hold reasons).
bool append_message(HandData& hand, Kind kind, const record::McapMessageView& msg,
                    bool analysis_only) {
  switch (kind) {
    case Kind::kIgnored:
    case Kind::kInstrument:  // append_practice()
    case Kind::kSceneObjects:
    case Kind::kSceneTissue:
      return true;
    case Kind::kMaster: {
      link::MasterState s;
      if (!decode_cdr(msg.data, s)) return false;
      auto& m = hand.master;
      m.t_ns.push_back(s.stamp_ns);
      m.publish_ns.push_back(static_cast<int64_t>(msg.publish_time_ns));
      m.seq.push_back(s.seq);
      m.p_W_m.emplace_back(s.position_W_m[0], s.position_W_m[1], s.position_W_m[2]);
      m.q_W.emplace_back(s.orientation_W_xyzw[3], s.orientation_W_xyzw[0], s.orientation_W_xyzw[1],
                         s.orientation_W_xyzw[2]);
      m.grasp.push_back(s.grasp);
      m.engaged.push_back(s.clutch);
      m.flags.push_back(s.flags);
      return true;
    }
    case Kind::kTarget: {
      link::ToolTarget t;
      if (!decode_cdr(msg.data, t)) return false;
      auto& tg = hand.target;
      tg.t_ns.push_back(t.stamp_ns);
      tg.source_stamp_ns.push_back(t.source_stamp_ns);
      tg.source_seq.push_back(t.source_seq);
      tg.hold.push_back(t.hold ? 1 : 0);
      tg.tip_F.push(t.stamp_ns, Eigen::Vector3d(t.tip_F_m[0], t.tip_F_m[1], t.tip_F_m[2]));
      tg.roll_rad.push_back(t.roll_rad);
      return true;
    }
    case Kind::kReceived: {
      record::TimingMsg t;
      if (!decode_cdr(msg.data, t)) return false;
      auto& rx = hand.received;
      rx.received_ns.push_back(t.received_ns);
      if (!analysis_only) rx.published_ns.push_back(t.published_ns);
      rx.seq.push_back(t.seq);
      return true;
    }
    case Kind::kFollower: {
      link::FollowerState f;
      if (!decode_cdr(msg.data, f)) return false;
      auto& fs = hand.follower;
      fs.tip_F.push(f.stamp_ns, Eigen::Vector3d(f.tip_F_m[0], f.tip_F_m[1], f.tip_F_m[2]));
      fs.roll_rad.push_back(f.roll_rad);
      fs.rcm_deviation_m.push_back(f.rcm_deviation_m);
      fs.adapter_state.push_back(static_cast<uint8_t>(f.state));
      if (!analysis_only) fs.reason.push_back(static_cast<uint8_t>(f.reason));
      return true;
    }
    case Kind::kWrist: {
      record::WristStateMsg w;
      if (!decode_cdr(msg.data, w)) return false;
      auto& ws = hand.wrist;
      ws.t_ns.push_back(w.stamp_ns);
      ws.current_a.emplace_back(w.current_command_a[0], w.current_command_a[1]);
      ws.temperature_c.emplace_back(w.temperature_reported_c[0], w.temperature_reported_c[1]);
      ws.copper_loss_w.emplace_back(w.copper_loss_w[0], w.copper_loss_w[1]);
      ws.protection.push_back(w.protection);
      return true;
    }
    case Kind::kClutch: {
      record::ClutchStateMsg c;
      if (!decode_cdr(msg.data, c)) return false;
      auto& p = hand.pedal;
      const uint8_t level = c.pedal_pressed ? 1 : 0;
      if (p.pressed.empty() || p.pressed.back() != level) {
        p.t_ns.push_back(c.stamp_ns);
        p.pressed.push_back(level);
      }
      return true;
    }
    case Kind::kTruth: {
      record::OperatorTruthMsg o;
      if (!decode_cdr(msg.data, o)) return false;
      if (!analysis_only) {
        hand.truth_hand_W.push(
            o.stamp_ns,
            Eigen::Vector3d(o.hand_position_m[0], o.hand_position_m[1], o.hand_position_m[2]));
      }
      const std::string_view label = o.segment_view();
      if (hand.segments.empty() || hand.segments.back().label != label) {
        hand.segments.push_back({std::string(label), o.stamp_ns, o.stamp_ns});
      } else {
        hand.segments.back().t_end_ns = o.stamp_ns;
      }
      return true;
    }
  }
  return true;
}

// Appends one practice-scene message; false when its payload does not decode.
bool append_practice(PracticeData& p, const Route& route, const record::McapMessageView& msg) {
  switch (route.kind) {
    case Kind::kInstrument: {
      record::InstrumentStateMsg m;
      if (!decode_cdr(msg.data, m)) return false;
      InstrumentSeries& s = p.instrument[route.hand];
      s.t_ns.push_back(m.stamp_ns);
      s.jaw_command_rad.push_back(m.jaw_command_rad);
      s.jaw_rad.push_back(0.5 * (m.jaw_a_rad + m.jaw_b_rad));
      s.grip_S_m.emplace_back(m.grip_position_m[0], m.grip_position_m[1], m.grip_position_m[2]);
      s.pinch_force_n.push_back(m.pinch_force_n);
      s.tissue_force_n.push_back(m.tissue_force_n);
      s.held_piece.push_back(m.held_piece);
      s.touches_other.push_back(m.touches_other_instrument ? 1 : 0);
      return true;
    }
    case Kind::kSceneObjects: {
      record::PracticeObjectsMsg m;
      if (!decode_cdr(msg.data, m)) return false;
      p.objects_t_ns.push_back(m.stamp_ns);
      auto& pos = p.piece_S_m.emplace_back();
      auto& in = p.piece_in_target.emplace_back();
      for (std::size_t k = 0; k < m.pieces; ++k) {
        const auto& x = m.piece_position_m[k];
        pos.emplace_back(x[0], x[1], x[2]);
        in.push_back(m.piece_in_target[k] ? 1 : 0);
      }
      p.board_top_m = m.board_center_m[2];
      p.piece_half_size_m = m.piece_half_size_m;
      p.target_radius_m = m.target_radius_m;
      p.target_center_m = {m.target_center_m[0], m.target_center_m[1]};
      return true;
    }
    case Kind::kSceneTissue: {
      record::TissueStateMsg m;
      if (!decode_cdr(msg.data, m)) return false;
      p.tissue_t_ns.push_back(m.stamp_ns);
      p.tissue_max_displacement_m.push_back(m.max_displacement_m);
      p.force_threshold_n = m.force_threshold_n;
      p.retraction_target_m = m.retraction_target_m;
      return true;
    }
    default:
      return true;
  }
}

bool is_practice(Kind k) {
  return k == Kind::kInstrument || k == Kind::kSceneObjects || k == Kind::kSceneTissue;
}

}  // namespace

namespace {

// Channel id → where its messages go (a vector: one look-up per message).
struct Routing {
  std::vector<HandData> hands;
  PracticeData practice;
  std::vector<Route> by_channel;  // index = channel id
  [[nodiscard]] const Route* find(uint16_t id) const {
    return id < by_channel.size() && by_channel[id].kind != Kind::kIgnored ? &by_channel[id]
                                                                           : nullptr;
  }
};

Routing route_channels(const record::McapReader& reader) {
  Routing out;
  // Hands in a fixed order (right, then left), whichever channels exist.
  std::map<std::string, std::size_t, std::less<>> hand_index;
  for (const char* side : {"right", "left"}) {
    for (const auto& [id, ch] : reader.channels()) {
      std::string_view s, suffix;
      if (ses::split_topic(ch.topic, s, suffix) && s == side) {
        hand_index[side] = out.hands.size();
        out.hands.emplace_back();
        out.hands.back().side = side;
        break;
      }
    }
  }
  for (const auto& [id, ch] : reader.channels()) {
    std::string_view side, suffix;
    Route r;
    if (ch.topic == ses::scene_topic(ses::kSceneObjects)) r.kind = Kind::kSceneObjects;
    if (ch.topic == ses::scene_topic(ses::kSceneTissue)) r.kind = Kind::kSceneTissue;
    if (r.kind == Kind::kIgnored && ses::split_topic(ch.topic, side, suffix) &&
        suffix == ses::kInstrument.suffix) {
      r = {out.practice.arms.size(), Kind::kInstrument};
      out.practice.arms.emplace_back(side);
      out.practice.instrument.emplace_back();
    }
    if (r.kind != Kind::kIgnored) {
      if (out.by_channel.size() <= id) out.by_channel.resize(std::size_t{id} + 1);
      out.by_channel[id] = r;
      continue;
    }
    if (!ses::split_topic(ch.topic, side, suffix)) continue;
    r = Route{hand_index.find(side)->second, Kind::kIgnored};
    if (suffix == ses::kMasterState.suffix) r.kind = Kind::kMaster;
    if (suffix == ses::kToolTarget.suffix) r.kind = Kind::kTarget;
    if (suffix == ses::kTiming.suffix) r.kind = Kind::kReceived;
    if (suffix == ses::kFollowerState.suffix) r.kind = Kind::kFollower;
    if (suffix == ses::kWrist.suffix) r.kind = Kind::kWrist;
    if (suffix == ses::kClutch.suffix) r.kind = Kind::kClutch;
    if (suffix == ses::kTruth.suffix) r.kind = Kind::kTruth;
    if (out.by_channel.size() <= id) out.by_channel.resize(std::size_t{id} + 1);
    out.by_channel[id] = r;
  }
  return out;
}

// With a summary, every series is allocated once at its recorded size (growing by doubling
// would hold up to twice the data, three times while moving). A truncated file grows. The
// counts are the file's word: bounded by what the file could hold, and a count that cannot be
// allocated only means growing as it reads. Hands whose series go to `spill` are not reserved.
void reserve_from_summary(const record::McapReader& reader, Routing& routing, bool spill) {
  if (!reader.has_summary()) return;
  const record::McapStatistics& stats = reader.statistics();
  for (std::size_t id = 0; id < routing.by_channel.size(); ++id) {
    const Route& r = routing.by_channel[id];
    if (r.kind == Kind::kIgnored || (spill && r.hand > 0)) continue;
    const auto c = stats.channel_message_counts.find(static_cast<uint16_t>(id));
    if (c == stats.channel_message_counts.end()) continue;
    const auto n = static_cast<std::size_t>(
        std::min<uint64_t>({c->second, stats.message_count, reader.file_size() / 4}));
    try {
      reserve_series(routing.hands[r.hand], r.kind, n);
    } catch (const std::bad_alloc&) {
    }
  }
}

// Reads `path`: the session's notes and hands; with `spill`, the hands after the first leave
// their series there.
SessionData read_into(const std::filesystem::path& path, SessionFileInfo* info, bool analysis_only,
                      SpillFile* spill) {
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
  Routing routing = route_channels(reader);
  reserve_from_summary(reader, routing, spill != nullptr);

  constexpr uint64_t kSpillEvery = 16384;  // messages of a spilled hand between two blocks
  std::vector<uint64_t> pending(routing.hands.size(), 0);
  uint64_t undecodable = 0;
  const record::McapScanReport report =
      reader.read_messages([&](const record::McapMessageView& msg) {
        const Route* r = routing.find(msg.channel_id);
        if (r == nullptr) return;
        if (is_practice(r->kind)) {
          if (!append_practice(routing.practice, *r, msg)) ++undecodable;
          return;
        }
        if (!append_message(routing.hands[r->hand], r->kind, msg, analysis_only)) {
          ++undecodable;
          return;
        }
        if (spill != nullptr && r->hand > 0 && ++pending[r->hand] == kSpillEvery) {
          spill->put(r->hand, routing.hands[r->hand]);
          pending[r->hand] = 0;
        }
      });
  data.hands = std::move(routing.hands);
  data.practice = std::move(routing.practice);
  if (spill != nullptr) {
    for (std::size_t h = 1; h < data.hands.size(); ++h) spill->put(h, data.hands[h]);
  }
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
  for (std::size_t h = 0; h < data.hands.size(); ++h) {
    HandData& hand = data.hands[h];
    std::vector<Segment> kept;
    for (auto& s : hand.segments) {
      if (s.label != "idle" && s.label != "clutch" && s.t_end_ns > s.t_begin_ns) kept.push_back(s);
    }
    hand.segments = std::move(kept);
    // A spilled hand's sizes are its spilled counts (series 0: master t, 12: target tip, 18:
    // follower tip).
    const SeriesCounts n = spill != nullptr ? spill->counts(h) : SeriesCounts{};
    const bool has_follower =
        spill != nullptr && h > 0 ? n[18] > 1 && n[12] > 1 : hand.has_follower();
    const bool has_master = spill != nullptr && h > 0 ? n[0] > 1 : hand.has_master();
    if (!has_follower)
      data.notes.push_back(hand.side + " hand: no follower channels, tracking not analysed");
    if (!has_master) data.notes.push_back(hand.side + " hand: no master-state channel");
  }
  if (data.hands.empty()) data.notes.push_back("no OpenMaster channels in this recording");
  if (info != nullptr) {
    info->messages = report.messages;
    info->channels = reader.channels().size();
    info->truncated = !report.status.ok() || !report.reached_data_end;
  }
  return data;
}

}  // namespace

SessionData read_session(const std::filesystem::path& path, SessionFileInfo* info) {
  return read_into(path, info, false, nullptr);
}

struct SessionStream::Impl {
  SpillFile spill;
  SessionData data;
  std::vector<bool> taken;
};

SessionStream::SessionStream(const std::filesystem::path& path, SessionFileInfo* info)
    : impl_(std::make_unique<Impl>()) {
  impl_->data = read_into(path, info, true, &impl_->spill);
  impl_->taken.assign(impl_->data.hands.size(), false);
}

SessionStream::~SessionStream() = default;

const SessionData& SessionStream::session() const noexcept { return impl_->data; }

HandData SessionStream::take_hand(std::size_t h) {
  HandData hand;
  take_hand(h, hand);
  return hand;
}

void SessionStream::take_hand(std::size_t h, HandData& hand) {
  if (h >= impl_->taken.size() || impl_->taken[h]) {
    throw std::logic_error("SessionStream::take_hand: hand " + std::to_string(h) +
                           " does not exist or was taken");
  }
  impl_->taken[h] = true;
  HandData next = std::move(impl_->data.hands[h]);
  impl_->data.hands[h] = HandData{};
  impl_->data.hands[h].side = next.side;
  if (h > 0) {
    // The spilled hand's series are empty here: each takes the matching buffer of `hand`.
    for_each_series(next, [&](std::size_t series, auto& v) {
      for_each_series(hand, [&](std::size_t s, auto& w) {
        if constexpr (std::is_same_v<decltype(v), decltype(w)>) {
          if (s == series && v.empty()) {
            w.clear();
            v.swap(w);
          }
        }
      });
    });
    impl_->spill.load(h, next);
  }
  hand = std::move(next);
}

}  // namespace openmaster::analysis
