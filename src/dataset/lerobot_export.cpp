// `openmaster export --lerobot`: sessions → LeRobot dataset (see lerobot_export.hpp).

#include "dataset/lerobot_export.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <span>

#include "link/messages.hpp"
#include "record/cdr.hpp"
#include "record/mcap_reader.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_layout.hpp"
#include "record/session_msgs.hpp"

namespace openmaster::dataset {
namespace {

namespace fs = std::filesystem;
namespace ses = record::session;
namespace pq = parquet;
using nlohmann::json;

using record::decode_cdr;

// A recorded stream: stamps (recording log time, ns) and `dim` values per sample.
struct Stream {
  explicit Stream(int d) : dim(d) {}
  int dim = 0;
  std::vector<int64_t> t;
  std::vector<double> v;
  void add(int64_t stamp, std::initializer_list<double> values) {
    t.push_back(stamp);
    v.insert(v.end(), values.begin(), values.end());
  }
  template <std::size_t N>
  void add(int64_t stamp, const std::array<double, N>& values) {
    t.push_back(stamp);
    v.insert(v.end(), values.begin(), values.end());
  }
  [[nodiscard]] bool empty() const { return t.empty(); }
};

// How each value of a stream is resampled.
enum class Interp : uint8_t { kLinear, kHold, kQuat };  // kQuat: the first of four (x y z w)

struct HandStreams {
  std::string side;
  Stream master{11};   // p_W (3), q_W xyzw (4), wrist q7 q8, grasp, engaged
  Stream pedal{1};     // pressed
  Stream target{6};    // tip_F (3), roll, jaw, hold
  Stream follower{4};  // tip_F (3), roll
  Stream joints{7};    // FR3 q1..q7
};

struct Session {
  fs::path path;
  std::string scenario;
  std::vector<HandStreams> hands;  // in side order: right, left
  uint64_t undecodable = 0;
};

Session read_session(const fs::path& path) {
  record::McapReader reader;
  const record::McapStatus st = reader.open(path);
  if (!st.ok() &&
      (st.error == record::McapError::kIoError || st.error == record::McapError::kNotMcap)) {
    throw ExportError(fmt::format("export {}: {} ({})", path.string(),
                                  record::mcap_error_name(st.error), st.message));
  }
  Session s;
  s.path = path;
  for (const auto& m : reader.metadata()) {
    if (m.name != ses::kSessionMetadata) continue;
    const auto it = m.metadata.find("scenario");
    if (it != m.metadata.end()) s.scenario = it->second;
  }
  // channel id → (hand, kind)
  struct Route {
    std::size_t hand;
    int kind;
  };
  std::map<uint16_t, Route> routes;
  std::map<std::string, std::size_t> hand_of;
  for (const auto& [id, ch] : reader.channels()) {
    std::string_view side, suffix;
    if (!ses::split_topic(ch.topic, side, suffix)) continue;
    int kind = -1;
    if (suffix == ses::kMasterState.suffix) kind = 0;
    if (suffix == ses::kClutch.suffix) kind = 1;
    if (suffix == ses::kToolTarget.suffix) kind = 2;
    if (suffix == ses::kFollowerState.suffix) kind = 3;
    if (suffix == ses::kFollowerJoints.suffix) kind = 4;
    if (kind < 0) continue;
    auto [it, fresh] = hand_of.try_emplace(std::string(side), 0);
    if (fresh) {
      HandStreams h;
      h.side = std::string(side);
      s.hands.push_back(std::move(h));
    }
    routes[id] = Route{0, kind};
  }
  // Right before left, whatever the channel order.
  std::sort(s.hands.begin(), s.hands.end(),
            [](const HandStreams& a, const HandStreams& b) { return a.side > b.side; });
  for (std::size_t i = 0; i < s.hands.size(); ++i) hand_of[s.hands[i].side] = i;
  for (auto& [id, r] : routes) {
    std::string_view side, suffix;
    ses::split_topic(reader.channels().at(id).topic, side, suffix);
    r.hand = hand_of.at(std::string(side));
  }
  const record::McapScanReport rep = reader.read_messages([&](const record::McapMessageView& m) {
    const auto it = routes.find(m.channel_id);
    if (it == routes.end()) return;
    HandStreams& h = s.hands[it->second.hand];
    const auto t = static_cast<int64_t>(m.log_time_ns);
    switch (it->second.kind) {
      case 0: {
        link::MasterState x;
        if (!decode_cdr(m.data, x)) break;
        h.master.add(
            t, {x.position_W_m[0], x.position_W_m[1], x.position_W_m[2], x.orientation_W_xyzw[0],
                x.orientation_W_xyzw[1], x.orientation_W_xyzw[2], x.orientation_W_xyzw[3],
                x.wrist_rad[0], x.wrist_rad[1], x.grasp, x.engaged() ? 1.0 : 0.0});
        return;
      }
      case 1: {
        record::ClutchStateMsg x;
        if (!decode_cdr(m.data, x)) break;
        h.pedal.add(t, {x.pedal_pressed ? 1.0 : 0.0});
        return;
      }
      case 2: {
        link::ToolTarget x;
        if (!decode_cdr(m.data, x)) break;
        h.target.add(
            t, {x.tip_F_m[0], x.tip_F_m[1], x.tip_F_m[2], x.roll_rad, x.jaw, x.hold ? 1.0 : 0.0});
        return;
      }
      case 3: {
        link::FollowerState x;
        if (!decode_cdr(m.data, x)) break;
        h.follower.add(t, {x.tip_F_m[0], x.tip_F_m[1], x.tip_F_m[2], x.roll_rad});
        return;
      }
      case 4: {
        record::ros::JointState x;
        if (!decode_cdr(m.data, x) || x.position.size() < 7) break;
        h.joints.add(t, {x.position[0], x.position[1], x.position[2], x.position[3], x.position[4],
                         x.position[5], x.position[6]});
        return;
      }
      default:
        break;
    }
    ++s.undecodable;
  });
  if (!rep.status.ok() && rep.messages == 0) {
    throw ExportError(fmt::format("export {}: {}", path.string(), rep.status.message));
  }
  s.hands.erase(std::remove_if(s.hands.begin(), s.hands.end(),
                               [](const HandStreams& h) { return h.master.t.size() < 2; }),
                s.hands.end());
  if (s.hands.empty()) {
    throw ExportError(fmt::format("export {}: no hand with a MasterState stream", path.string()));
  }
  return s;
}

// Resamples a stream at increasing frame times (one cursor per stream).
class Resampler {
 public:
  Resampler(const Stream& s, std::vector<Interp> how) : s_(s), how_(std::move(how)) {}
  // Values at time t into out[0..dim).
  void at(int64_t t, double* out) {
    const int d = s_.dim;
    if (s_.t.empty()) {
      std::fill(out, out + d, 0.0);
      return;
    }
    while (i_ + 1 < s_.t.size() && s_.t[i_ + 1] <= t) ++i_;
    const double* a = &s_.v[i_ * static_cast<std::size_t>(d)];
    if (t <= s_.t.front() || i_ + 1 >= s_.t.size()) {
      std::copy(a, a + d, out);
      return;
    }
    const double* b = &s_.v[(i_ + 1) * static_cast<std::size_t>(d)];
    const double span = static_cast<double>(s_.t[i_ + 1] - s_.t[i_]);
    const double f = span > 0 ? static_cast<double>(t - s_.t[i_]) / span : 0.0;
    for (int k = 0; k < d; ++k) {
      switch (how_[static_cast<std::size_t>(k)]) {
        case Interp::kLinear:
          out[k] = a[k] + f * (b[k] - a[k]);
          break;
        case Interp::kHold:
          out[k] = a[k];
          break;
        case Interp::kQuat: {
          double dot = 0;
          for (int j = 0; j < 4; ++j) dot += a[k + j] * b[k + j];
          const double sb = dot < 0 ? -1.0 : 1.0;
          double n = 0;
          for (int j = 0; j < 4; ++j) {
            out[k + j] = (1 - f) * a[k + j] + f * sb * b[k + j];
            n += out[k + j] * out[k + j];
          }
          n = std::sqrt(n);
          for (int j = 0; j < 4; ++j) out[k + j] = n > 0 ? out[k + j] / n : a[k + j];
          k += 3;
          break;
        }
      }
    }
  }

 private:
  const Stream& s_;
  std::vector<Interp> how_;
  std::size_t i_ = 0;
};

// One hand's values at a frame.
struct HandFrame {
  std::array<double, 11> master{};
  double pedal = 0;
  std::array<double, 6> target{};
  std::array<double, 4> follower{};
  std::array<double, 7> joints{};
};

const std::vector<Interp> kMasterInterp = {Interp::kLinear, Interp::kLinear, Interp::kLinear,
                                           Interp::kQuat,   Interp::kQuat,   Interp::kQuat,
                                           Interp::kQuat,   Interp::kLinear, Interp::kLinear,
                                           Interp::kLinear, Interp::kHold};
const std::vector<Interp> kTargetInterp = {Interp::kLinear, Interp::kLinear, Interp::kLinear,
                                           Interp::kLinear, Interp::kLinear, Interp::kHold};

// The names of the vectors' elements, and how frames fill them.
struct Layout {
  std::vector<std::string> state_names, action_names;
  json modality;  // {"state": {name: {start, end}}, "action": {…}}
};

const char* kVersiusActionFields[13] = {
    "x",           "y",         "z",         "quat_x",        "quat_y", "quat_z",
    "quat_w",      "clutchBtn", "energyBtn", "thumbstickBtn", "pince",  "thumbstick_x",
    "thumbstick_y"};

Layout make_layout(const std::vector<std::string>& sides, bool versius) {
  Layout l;
  auto slice = [&](const char* group, const std::string& name, std::size_t start, std::size_t end) {
    l.modality[group][name] = {{"start", start}, {"end", end}};
  };
  if (versius) {
    for (const char* side : {"left", "right"}) {
      const std::size_t at = l.action_names.size();
      for (const char* f : kVersiusActionFields)
        l.action_names.push_back(std::string(f) + "_" + side);
      slice("action", std::string(side) + "_position", at, at + 3);
      slice("action", std::string(side) + "_orientation", at + 3, at + 7);
      slice("action", std::string(side) + "_clutch", at + 7, at + 8);
      slice("action", std::string(side) + "_gripper", at + 10, at + 11);
    }
    while (l.action_names.size() < 100) {
      l.action_names.push_back(fmt::format("pad_{}", l.action_names.size()));
    }
    l.state_names = {"haptic_left_armengageable", "haptic_right_armengageable"};
    for (int i = 0; i < 5; ++i) l.state_names.push_back(fmt::format("arm_{}_color", i));
    for (int i = 0; i < 5; ++i) l.state_names.push_back(fmt::format("arm_{}_instrtype", i));
    for (const char* n : {"translationscaling", "rotationscaling", "electroSurgeryMode_left",
                          "electroSurgeryMode_right", "hapticengaged_left", "hapticengaged_right",
                          "icgmode", "icgenabled", "armlinkedtohaptic_left",
                          "armlinkedtohaptic_right", "instrtype_left", "instrtype_right"}) {
      l.state_names.push_back(n);
    }
    slice("state", "translation_scaling", 12, 13);
    slice("state", "rotation_scaling", 13, 14);
    slice("state", "engaged", 16, 18);
    while (l.state_names.size() < 100) {
      l.state_names.push_back(fmt::format("pad_{}", l.state_names.size()));
    }
    return l;
  }
  for (const std::string& s : sides) {
    const std::size_t at = l.state_names.size();
    for (const char* n :
         {"tool_W_x_m",     "tool_W_y_m",    "tool_W_z_m",   "tool_W_qx",    "tool_W_qy",
          "tool_W_qz",      "tool_W_qw",     "wrist_q7_rad", "wrist_q8_rad", "grasp",
          "clutch_engaged", "pedal_pressed", "tip_F_x_m",    "tip_F_y_m",    "tip_F_z_m",
          "roll_rad",       "fr3_q1_rad",    "fr3_q2_rad",   "fr3_q3_rad",   "fr3_q4_rad",
          "fr3_q5_rad",     "fr3_q6_rad",    "fr3_q7_rad"}) {
      l.state_names.push_back(s + "." + n);
    }
    slice("state", s + "_tool_position", at, at + 3);
    slice("state", s + "_tool_orientation", at + 3, at + 7);
    slice("state", s + "_wrist", at + 7, at + 9);
    slice("state", s + "_grasp", at + 9, at + 10);
    slice("state", s + "_clutch", at + 10, at + 12);
    slice("state", s + "_tip_position", at + 12, at + 15);
    slice("state", s + "_tip_roll", at + 15, at + 16);
    slice("state", s + "_follower_joints", at + 16, at + 23);
    const std::size_t a = l.action_names.size();
    for (const char* n : {"target_tip_F_x_m", "target_tip_F_y_m", "target_tip_F_z_m",
                          "target_roll_rad", "target_jaw", "target_hold"}) {
      l.action_names.push_back(s + "." + n);
    }
    slice("action", s + "_tip_position", a, a + 3);
    slice("action", s + "_tip_roll", a + 3, a + 4);
    slice("action", s + "_jaw", a + 4, a + 5);
    slice("action", s + "_hold", a + 5, a + 6);
  }
  return l;
}

void fill_frame(const std::vector<std::string>& sides, const std::vector<HandFrame>& hands,
                bool versius, double translation_scaling, float* state, float* action) {
  if (versius) {
    std::fill(state, state + 100, 0.0F);
    std::fill(action, action + 100, 0.0F);
    state[12] = static_cast<float>(translation_scaling);
    state[13] = 1.0F;
    for (std::size_t h = 0; h < sides.size(); ++h) {
      const bool left = sides[h] == "left";
      const HandFrame& f = hands[h];
      float* a = action + (left ? 0 : 13);
      for (int k = 0; k < 7; ++k) a[k] = static_cast<float>(f.master[static_cast<std::size_t>(k)]);
      a[7] = static_cast<float>(f.pedal);
      a[10] = static_cast<float>(f.master[9]);
      state[left ? 0 : 1] = 1.0F;                                // armengageable
      state[left ? 16 : 17] = static_cast<float>(f.master[10]);  // hapticengaged
      state[left ? 20 : 21] = left ? 0.0F : 1.0F;                // arm slot the hand drives
    }
    for (const char* side : {"left", "right"}) {
      if (std::find(sides.begin(), sides.end(), side) == sides.end()) {
        state[std::string(side) == "left" ? 20 : 21] = -1.0F;  // no arm
      }
    }
    return;
  }
  for (std::size_t h = 0; h < sides.size(); ++h) {
    const HandFrame& f = hands[h];
    float* s = state + h * 23;
    for (std::size_t k = 0; k < 11; ++k) s[k] = static_cast<float>(f.master[k]);
    s[11] = static_cast<float>(f.pedal);
    for (std::size_t k = 0; k < 4; ++k) s[12 + k] = static_cast<float>(f.follower[k]);
    for (std::size_t k = 0; k < 7; ++k) s[16 + k] = static_cast<float>(f.joints[k]);
    float* a = action + h * 6;
    for (std::size_t k = 0; k < 6; ++k) a[k] = static_cast<float>(f.target[k]);
  }
}

// Per-dimension statistics of float32 values (as written), in double: LeRobot's min, max, mean,
// std (population) and count.
struct Stats {
  std::vector<double> min, max, sum, sum2;
  int64_t count = 0;
  explicit Stats(std::size_t dim = 1)
      : min(dim, INFINITY), max(dim, -INFINITY), sum(dim, 0.0), sum2(dim, 0.0) {}
  void add(const double* x) {
    for (std::size_t k = 0; k < min.size(); ++k) {
      min[k] = std::min(min[k], x[k]);
      max[k] = std::max(max[k], x[k]);
      sum[k] += x[k];
      sum2[k] += x[k] * x[k];
    }
    ++count;
  }
  void merge(const Stats& o) {
    for (std::size_t k = 0; k < min.size(); ++k) {
      min[k] = std::min(min[k], o.min[k]);
      max[k] = std::max(max[k], o.max[k]);
      sum[k] += o.sum[k];
      sum2[k] += o.sum2[k];
    }
    count += o.count;
  }
  [[nodiscard]] std::vector<double> mean() const {
    std::vector<double> m(min.size());
    for (std::size_t k = 0; k < m.size(); ++k)
      m[k] = count ? sum[k] / static_cast<double>(count) : 0;
    return m;
  }
  [[nodiscard]] std::vector<double> std_dev() const {
    std::vector<double> s(min.size());
    const std::vector<double> m = mean();
    for (std::size_t k = 0; k < s.size(); ++k) {
      const double v = count ? sum2[k] / static_cast<double>(count) - m[k] * m[k] : 0.0;
      s[k] = std::sqrt(std::max(0.0, v));
    }
    return s;
  }
  [[nodiscard]] json to_json() const {
    return {{"min", min}, {"max", max}, {"mean", mean()}, {"std", std_dev()}, {"count", {count}}};
  }
};

// The frames of one episode, column by column.
struct Episode {
  int task_index = 0;
  std::vector<float> state, action, timestamp;  // state/action: frames × width
  std::vector<int64_t> frame_index;
  std::map<std::string, Stats> stats;  // feature → stats
  [[nodiscard]] std::size_t frames() const { return timestamp.size(); }
};

const std::vector<std::string> kScalarFeatures = {"timestamp", "frame_index", "episode_index",
                                                  "index", "task_index"};

json feature_json(const std::string& dtype, std::size_t n, const std::vector<std::string>* names) {
  json f = {{"dtype", dtype}, {"shape", {n}}};
  f["names"] = names != nullptr ? json(*names) : json(nullptr);
  return f;
}

// The Hugging Face `datasets` features of the data files (their "huggingface" Parquet metadata,
// which LeRobot's loader reads for the column types).
std::string hf_features(std::size_t state_width, std::size_t action_width) {
  auto seq = [](std::size_t n) {
    return json{{"feature", {{"dtype", "float32"}, {"_type", "Value"}}},
                {"length", n},
                {"_type", "Sequence"}};
  };
  json f = {{"observation.state", seq(state_width)},
            {"action", seq(action_width)},
            {"timestamp", {{"dtype", "float32"}, {"_type", "Value"}}},
            {"frame_index", {{"dtype", "int64"}, {"_type", "Value"}}},
            {"episode_index", {{"dtype", "int64"}, {"_type", "Value"}}},
            {"index", {{"dtype", "int64"}, {"_type", "Value"}}},
            {"task_index", {{"dtype", "int64"}, {"_type", "Value"}}}};
  return json{{"info", {{"features", f}}}}.dump();
}

const std::vector<pq::ColumnSpec> kDataSchema = {{"observation.state", pq::Type::kFloat, true},
                                                 {"action", pq::Type::kFloat, true},
                                                 {"timestamp", pq::Type::kFloat},
                                                 {"frame_index", pq::Type::kInt64},
                                                 {"episode_index", pq::Type::kInt64},
                                                 {"index", pq::Type::kInt64},
                                                 {"task_index", pq::Type::kInt64}};

// Rows [r0, r1) of an episode as the data file's columns.
std::vector<pq::Column> data_columns(const Episode& e, std::size_t r0, std::size_t r1,
                                     std::size_t sw, std::size_t aw, int64_t episode_index,
                                     int64_t first_index) {
  pq::Column st = pq::make_column(pq::Type::kFloat, true),
             ac = pq::make_column(pq::Type::kFloat, true), ts = pq::make_column(pq::Type::kFloat),
             fi = pq::make_column(pq::Type::kInt64), ei = pq::make_column(pq::Type::kInt64),
             ix = pq::make_column(pq::Type::kInt64), ti = pq::make_column(pq::Type::kInt64);
  for (std::size_t r = r0; r < r1; ++r) {
    pq::append_row(st, std::span<const float>(e.state.data() + r * sw, sw));
    pq::append_row(ac, std::span<const float>(e.action.data() + r * aw, aw));
    ts.f32.push_back(e.timestamp[r]);
    fi.i64.push_back(e.frame_index[r]);
    ei.i64.push_back(episode_index);
    ix.i64.push_back(first_index + static_cast<int64_t>(r));
    ti.i64.push_back(e.task_index);
  }
  return {st, ac, ts, fi, ei, ix, ti};
}

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream o(p, std::ios::binary);
  o << text;
  if (!o) throw ExportError("export: cannot write " + p.string());
}

}  // namespace

namespace {

// The episodes of every session, their tasks and statistics: what the layouts write.
struct Dataset {
  std::vector<std::string> sides;
  Layout layout;
  std::size_t sw = 0, aw = 0;  // state and action widths
  std::vector<std::string> tasks;
  std::vector<Episode> episodes;
  std::vector<int64_t> first_index;     // global index of each episode's first frame
  std::map<std::string, Stats> totals;  // over every frame
  int64_t frames = 0;
};

// A session's streams at the frame times: state and action rows, and whether any hand is engaged.
struct Frames {
  std::size_t n = 0;
  std::vector<float> state, action;
  std::vector<uint8_t> engaged;
};

Frames resample(const Session& s, const Dataset& d, const ExportOptions& opt) {
  // Frame times over the span of the MasterState streams.
  int64_t t0 = INT64_MAX, t1 = INT64_MIN;
  for (const auto& h : s.hands) {
    t0 = std::min(t0, h.master.t.front());
    t1 = std::max(t1, h.master.t.back());
  }
  Frames f;
  f.n = static_cast<std::size_t>(std::floor(static_cast<double>(t1 - t0) * opt.fps / 1e9)) + 1;
  f.state.resize(f.n * d.sw);
  f.action.resize(f.n * d.aw);
  f.engaged.assign(f.n, 0);
  std::vector<Resampler> rm, rp, rt, rf, rj;
  for (const auto& h : s.hands) {
    rm.emplace_back(h.master, kMasterInterp);
    rp.emplace_back(h.pedal, std::vector<Interp>{Interp::kHold});
    rt.emplace_back(h.target, kTargetInterp);
    rf.emplace_back(h.follower, std::vector<Interp>(4, Interp::kLinear));
    rj.emplace_back(h.joints, std::vector<Interp>(7, Interp::kLinear));
  }
  std::vector<HandFrame> hf(s.hands.size());
  for (std::size_t k = 0; k < f.n; ++k) {
    const int64_t t =
        t0 + static_cast<int64_t>(std::llround(static_cast<double>(k) * 1e9 / opt.fps));
    for (std::size_t h = 0; h < s.hands.size(); ++h) {
      rm[h].at(t, hf[h].master.data());
      rp[h].at(t, &hf[h].pedal);
      rt[h].at(t, hf[h].target.data());
      rf[h].at(t, hf[h].follower.data());
      rj[h].at(t, hf[h].joints.data());
      if (hf[h].master[10] > 0.5) f.engaged[k] = 1;
    }
    fill_frame(d.sides, hf, opt.versius, opt.translation_scaling, f.state.data() + k * d.sw,
               f.action.data() + k * d.aw);
  }
  return f;
}

// The frame ranges that become episodes: the session, or each engaged run long enough.
std::vector<std::pair<std::size_t, std::size_t>> episode_runs(const Frames& f,
                                                              const ExportOptions& opt,
                                                              const fs::path& path,
                                                              ExportReport& report) {
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  if (opt.split == EpisodeSplit::kSession) {
    runs.emplace_back(0, f.n);
    return runs;
  }
  const std::size_t n_frames = f.n;
  const std::vector<uint8_t>& engaged = f.engaged;
  const auto min_frames = static_cast<std::size_t>(std::ceil(opt.min_engagement_s * opt.fps));
  std::size_t dropped = 0;
  for (std::size_t k = 0; k < n_frames;) {
    if (!engaged[k]) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e < n_frames && engaged[e]) ++e;
    if (e - k >= min_frames) {
      runs.emplace_back(k, e);
    } else {
      ++dropped;
    }
    k = e;
  }
  if (dropped > 0) {
    report.notes.push_back(fmt::format("{}: {} engagements shorter than {} s not exported",
                                       path.string(), dropped, opt.min_engagement_s));
  }
  if (runs.empty()) {
    report.notes.push_back(fmt::format("{}: no engagement: no episode", path.string()));
  }
  return runs;
}

// Reads a session, checks it against the first one's hands, and adds its episodes.
void add_session(const fs::path& path, bool first, const ExportOptions& opt, Dataset& d,
                 ExportReport& report) {
  const Session s = read_session(path);
  std::vector<std::string> these;
  for (const auto& h : s.hands) these.push_back(h.side);
  if (first) {
    d.sides = these;
    d.layout = make_layout(d.sides, opt.versius);
    d.sw = d.layout.state_names.size();
    d.aw = d.layout.action_names.size();
    report.hands = d.sides;
  } else if (these != d.sides) {
    throw ExportError(fmt::format("export {}: hands {} where the first session has {}",
                                  path.string(), fmt::join(these, "+"), fmt::join(d.sides, "+")));
  }
  if (s.undecodable > 0) {
    report.notes.push_back(
        fmt::format("{}: {} messages not decodable, skipped", path.string(), s.undecodable));
  }
  for (const auto& h : s.hands) {
    for (const auto& [what, st] :
         {std::pair{"tool targets", &h.target}, std::pair{"follower states", &h.follower},
          std::pair{"follower joints", &h.joints}}) {
      if (st->empty()) {
        report.notes.push_back(
            fmt::format("{}: {} hand has no {}: zeros", path.string(), h.side, what));
      }
    }
  }
  const std::string task =
      !opt.task.empty()
          ? opt.task
          : "OpenMaster " + (s.scenario.empty() ? std::string("session") : s.scenario);
  auto tit = std::find(d.tasks.begin(), d.tasks.end(), task);
  const int task_index = static_cast<int>(tit - d.tasks.begin());
  if (tit == d.tasks.end()) d.tasks.push_back(task);

  const Frames f = resample(s, d, opt);
  for (const auto& [k0, k1] : episode_runs(f, opt, path, report)) {
    Episode e;
    e.task_index = task_index;
    e.state.assign(f.state.begin() + static_cast<std::ptrdiff_t>(k0 * d.sw),
                   f.state.begin() + static_cast<std::ptrdiff_t>(k1 * d.sw));
    e.action.assign(f.action.begin() + static_cast<std::ptrdiff_t>(k0 * d.aw),
                    f.action.begin() + static_cast<std::ptrdiff_t>(k1 * d.aw));
    for (std::size_t k = k0; k < k1; ++k) {
      // Seconds from the episode's first frame, float32 as LeRobot stores it.
      e.timestamp.push_back(static_cast<float>(static_cast<double>(k - k0) / opt.fps));
      e.frame_index.push_back(static_cast<int64_t>(k - k0));
    }
    d.episodes.push_back(std::move(e));
  }
}

// Statistics of every feature per episode and over all frames (of the values as written).
void compute_stats(Dataset& d) {
  const std::size_t sw = d.sw, aw = d.aw;
  int64_t index = 0;
  for (std::size_t ei = 0; ei < d.episodes.size(); ++ei) {
    Episode& e = d.episodes[ei];
    d.first_index.push_back(index);
    Stats s_state(sw), s_action(aw), s_ts, s_fi, s_ei, s_ix, s_ti;
    std::vector<double> buf(std::max(sw, aw));
    for (std::size_t r = 0; r < e.frames(); ++r) {
      for (std::size_t k = 0; k < sw; ++k) buf[k] = e.state[r * sw + k];
      s_state.add(buf.data());
      for (std::size_t k = 0; k < aw; ++k) buf[k] = e.action[r * aw + k];
      s_action.add(buf.data());
      const double ts = e.timestamp[r], fi = static_cast<double>(e.frame_index[r]),
                   epi = static_cast<double>(ei),
                   ix = static_cast<double>(index + static_cast<int64_t>(r)), ti = e.task_index;
      s_ts.add(&ts);
      s_fi.add(&fi);
      s_ei.add(&epi);
      s_ix.add(&ix);
      s_ti.add(&ti);
    }
    e.stats = {{"observation.state", s_state},
               {"action", s_action},
               {"timestamp", s_ts},
               {"frame_index", s_fi},
               {"episode_index", s_ei},
               {"index", s_ix},
               {"task_index", s_ti}};
    for (const auto& [name, st] : e.stats) {
      auto [it, fresh] = d.totals.try_emplace(name, st);
      if (!fresh) it->second.merge(st);
    }
    index += static_cast<int64_t>(e.frames());
  }
  d.frames = index;
}

constexpr int kChunksSize = 1000;
constexpr std::size_t kRowGroupRows = 1 << 16;

// How the data files are written.
struct DataFiles {
  pq::WriterOptions options;
  std::string hf;  // their "huggingface" metadata
};

void write_episode_rows(pq::Writer& w, const Dataset& d, std::size_t ei) {
  const Episode& e = d.episodes[ei];
  for (std::size_t r0 = 0; r0 < e.frames(); r0 += kRowGroupRows) {
    const std::size_t r1 = std::min(e.frames(), r0 + kRowGroupRows);
    w.write_row_group(
        data_columns(e, r0, r1, d.sw, d.aw, static_cast<int64_t>(ei), d.first_index[ei]));
  }
}

// v2.1: a data file per episode, meta/episodes.jsonl, episodes_stats.jsonl, tasks.jsonl.
void write_v21(const fs::path& tmp, const Dataset& d, const DataFiles& files, json& info) {
  info["total_chunks"] = (d.episodes.size() + kChunksSize - 1) / kChunksSize;
  info["total_videos"] = 0;
  info["data_path"] = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet";
  info["video_path"] = nullptr;
  std::string episodes_jsonl, stats_jsonl, tasks_jsonl;
  for (std::size_t ei = 0; ei < d.episodes.size(); ++ei) {
    const Episode& e = d.episodes[ei];
    const fs::path file =
        tmp / fmt::format("data/chunk-{:03d}/episode_{:06d}.parquet", ei / kChunksSize, ei);
    fs::create_directories(file.parent_path());
    pq::Writer w(file.string(), kDataSchema, files.options);
    write_episode_rows(w, d, ei);
    w.set_metadata("huggingface", files.hf);
    w.finish();
    episodes_jsonl += json{{"episode_index", ei},
                           {"tasks", {d.tasks[static_cast<std::size_t>(e.task_index)]}},
                           {"length", e.frames()}}
                          .dump() +
                      "\n";
    json st = json::object();
    for (const auto& [name, s] : e.stats) st[name] = s.to_json();
    stats_jsonl += json{{"episode_index", ei}, {"stats", st}}.dump() + "\n";
  }
  for (std::size_t t = 0; t < d.tasks.size(); ++t) {
    tasks_jsonl += json{{"task_index", t}, {"task", d.tasks[t]}}.dump() + "\n";
  }
  write_text(tmp / "meta/episodes.jsonl", episodes_jsonl);
  write_text(tmp / "meta/episodes_stats.jsonl", stats_jsonl);
  write_text(tmp / "meta/tasks.jsonl", tasks_jsonl);
}

// v3.0 data files of whole episodes, up to file_rows rows each; returns each episode's
// (chunk, file).
std::vector<std::pair<int64_t, int64_t>> write_v30_data(const fs::path& tmp, const Dataset& d,
                                                        const DataFiles& files,
                                                        std::size_t file_rows) {
  std::vector<std::pair<int64_t, int64_t>> file_of(d.episodes.size());
  std::unique_ptr<pq::Writer> w;
  std::size_t rows = 0;
  int64_t file = -1;
  for (std::size_t ei = 0; ei < d.episodes.size(); ++ei) {
    if (!w || rows + d.episodes[ei].frames() > file_rows) {
      if (w) {
        w->set_metadata("huggingface", files.hf);
        w->finish();
      }
      ++file;
      const fs::path p = tmp / fmt::format("data/chunk-{:03d}/file-{:03d}.parquet",
                                           file / kChunksSize, file % kChunksSize);
      fs::create_directories(p.parent_path());
      w = std::make_unique<pq::Writer>(p.string(), kDataSchema, files.options);
      rows = 0;
    }
    write_episode_rows(*w, d, ei);
    rows += d.episodes[ei].frames();
    file_of[ei] = {file / kChunksSize, file % kChunksSize};
  }
  w->set_metadata("huggingface", files.hf);
  w->finish();
  return file_of;
}

// meta/tasks.parquet, as pandas writes a DataFrame indexed by the task text (LeRobot reads it
// with pandas and looks tasks up by that index).
void write_v30_tasks(const fs::path& tmp, const Dataset& d, const pq::WriterOptions& wopt) {
  pq::Writer w(
      (tmp / "meta/tasks.parquet").string(),
      {{"task_index", pq::Type::kInt64}, {"task", pq::Type::kByteArray, false, false, true}}, wopt);
  pq::Column ti = pq::make_column(pq::Type::kInt64), tt = pq::make_column(pq::Type::kByteArray);
  for (std::size_t t = 0; t < d.tasks.size(); ++t) {
    ti.i64.push_back(static_cast<int64_t>(t));
    tt.bytes.push_back(d.tasks[t]);
  }
  w.write_row_group(std::vector<pq::Column>{ti, tt});
  const json pandas = {{"index_columns", {"task"}},
                       {"column_indexes",
                        {{{"name", nullptr},
                          {"field_name", nullptr},
                          {"pandas_type", "unicode"},
                          {"numpy_type", "object"},
                          {"metadata", {{"encoding", "UTF-8"}}}}}},
                       {"columns",
                        {{{"name", "task_index"},
                          {"field_name", "task_index"},
                          {"pandas_type", "int64"},
                          {"numpy_type", "int64"},
                          {"metadata", nullptr}},
                         {{"name", "task"},
                          {"field_name", "task"},
                          {"pandas_type", "unicode"},
                          {"numpy_type", "object"},
                          {"metadata", nullptr}}}},
                       {"creator", {{"library", "openmaster"}, {"version", "1"}}},
                       {"pandas_version", "2.2.3"}};
  w.set_metadata("pandas", pandas.dump());
  w.finish();
}

// meta/episodes/chunk-000/file-000.parquet: one row per episode (index ranges, tasks, stats).
void write_v30_episodes(const fs::path& tmp, const Dataset& d,
                        const std::vector<std::pair<int64_t, int64_t>>& file_of,
                        const pq::WriterOptions& wopt) {
  std::vector<pq::ColumnSpec> schema = {
      {"episode_index", pq::Type::kInt64},   {"tasks", pq::Type::kByteArray, true, false, true},
      {"length", pq::Type::kInt64},          {"data/chunk_index", pq::Type::kInt64},
      {"data/file_index", pq::Type::kInt64}, {"dataset_from_index", pq::Type::kInt64},
      {"dataset_to_index", pq::Type::kInt64}};
  const std::vector<std::string> feats = {"observation.state", "action", "timestamp", "frame_index",
                                          "episode_index",     "index",  "task_index"};
  for (const std::string& f : feats) {
    for (const char* k : {"min", "max", "mean", "std"}) {
      schema.push_back({"stats/" + f + "/" + k, pq::Type::kDouble, true});
    }
    schema.push_back({"stats/" + f + "/count", pq::Type::kInt64, true});
  }
  schema.push_back({"meta/episodes/chunk_index", pq::Type::kInt64});
  schema.push_back({"meta/episodes/file_index", pq::Type::kInt64});
  std::vector<pq::Column> cols;
  for (const auto& s : schema) cols.push_back(pq::make_column(s.type, s.list));
  for (std::size_t ei = 0; ei < d.episodes.size(); ++ei) {
    const Episode& e = d.episodes[ei];
    std::size_t c = 0;
    cols[c++].i64.push_back(static_cast<int64_t>(ei));
    cols[c].bytes.push_back(d.tasks[static_cast<std::size_t>(e.task_index)]);
    cols[c++].offsets.push_back(static_cast<int64_t>(cols[1].bytes.size()));
    cols[c++].i64.push_back(static_cast<int64_t>(e.frames()));
    cols[c++].i64.push_back(file_of[ei].first);
    cols[c++].i64.push_back(file_of[ei].second);
    cols[c++].i64.push_back(d.first_index[ei]);
    cols[c++].i64.push_back(d.first_index[ei] + static_cast<int64_t>(e.frames()));
    for (const std::string& f : feats) {
      const Stats& s = e.stats.at(f);
      for (const std::vector<double>& v : {s.min, s.max, s.mean(), s.std_dev()}) {
        pq::append_row(cols[c++], std::span<const double>(v));
      }
      cols[c].i64.push_back(s.count);
      cols[c].offsets.push_back(static_cast<int64_t>(cols[c].i64.size()));
      ++c;
    }
    cols[c++].i64.push_back(0);
    cols[c++].i64.push_back(0);
  }
  const fs::path p = tmp / "meta/episodes/chunk-000/file-000.parquet";
  fs::create_directories(p.parent_path());
  pq::Writer w(p.string(), schema, wopt);
  w.write_row_group(cols);
  w.finish();
}

json info_json(const Dataset& d, const ExportOptions& opt) {
  json features = {{"observation.state", feature_json("float32", d.sw, &d.layout.state_names)},
                   {"action", feature_json("float32", d.aw, &d.layout.action_names)},
                   {"timestamp", feature_json("float32", 1, nullptr)},
                   {"frame_index", feature_json("int64", 1, nullptr)},
                   {"episode_index", feature_json("int64", 1, nullptr)},
                   {"index", feature_json("int64", 1, nullptr)},
                   {"task_index", feature_json("int64", 1, nullptr)}};
  return {{"codebase_version", opt.layout},
          {"robot_type", opt.versius ? "openmaster_versius_layout" : "openmaster"},
          {"total_episodes", d.episodes.size()},
          {"total_frames", d.frames},
          {"total_tasks", d.tasks.size()},
          {"chunks_size", kChunksSize},
          {"fps", opt.fps},
          {"splits", {{"train", fmt::format("0:{}", d.episodes.size())}}},
          {"features", features}};
}

}  // namespace

ExportReport export_lerobot(const std::vector<fs::path>& sessions, const fs::path& out,
                            const ExportOptions& opt) {
  if (sessions.empty()) throw ExportError("export: no session given");
  if (!(opt.fps > 0.0 && opt.fps <= 1000.0)) {
    throw ExportError(fmt::format("export: fps {} (0 < fps ≤ 1000)", opt.fps));
  }
  if (opt.layout != "v2.1" && opt.layout != "v3.0") {
    throw ExportError("export: layout '" + opt.layout + "' (v2.1 or v3.0)");
  }
  if (fs::exists(out)) throw ExportError("export: " + out.string() + " exists (not overwritten)");
  ExportReport report;
  Dataset d;
  for (std::size_t si = 0; si < sessions.size(); ++si) {
    add_session(sessions[si], si == 0, opt, d, report);
  }
  if (d.episodes.empty()) throw ExportError("export: no episode to write (no engagement)");
  compute_stats(d);
  report.state_width = d.sw;
  report.action_width = d.aw;
  report.episodes = static_cast<int>(d.episodes.size());
  report.frames = d.frames;

  // The dataset, in a temporary directory renamed at the end.
  const fs::path tmp = out.string() + ".tmp." + std::to_string(::getpid());
  fs::remove_all(tmp);
  fs::create_directories(tmp / "meta");
  struct Cleanup {
    fs::path p;
    bool keep = false;
    ~Cleanup() {
      std::error_code ec;
      if (!keep) fs::remove_all(p, ec);
    }
  } cleanup{tmp};

  DataFiles files;
  files.options.codec = opt.codec;
  files.options.created_by = "OpenMaster export --lerobot";
  files.hf = hf_features(d.sw, d.aw);
  json info = info_json(d, opt);
  json stats_all = json::object();
  for (const auto& [name, st] : d.totals) stats_all[name] = st.to_json();
  write_text(tmp / "meta/stats.json", stats_all.dump(2) + "\n");
  write_text(tmp / "meta/modality.json", d.layout.modality.dump(2) + "\n");
  if (opt.layout == "v2.1") {
    write_v21(tmp, d, files, info);
  } else {
    for (auto& [name, f] : info["features"].items()) f["fps"] = opt.fps;  // as LeRobot v3.0
    info["data_path"] = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet";
    info["video_path"] = nullptr;
    info["data_files_size_in_mb"] = 100;
    info["video_files_size_in_mb"] = 200;
    const auto file_of = write_v30_data(tmp, d, files, opt.file_rows);
    write_v30_tasks(tmp, d, files.options);
    write_v30_episodes(tmp, d, file_of, files.options);
  }
  write_text(tmp / "meta/info.json", info.dump(2) + "\n");
  write_text(tmp / "meta/README.md",
             fmt::format("# OpenMaster sessions as a LeRobot {} dataset\n\n"
                         "Written by `openmaster export --lerobot` from {} session(s): {} "
                         "episode(s), {} frames at {} Hz, hands {}.\n"
                         "Frames are resampled on the recording's log time: continuous values "
                         "interpolated linearly, orientations by normalised linear interpolation "
                         "of the quaternions, flags held from the last sample.\n"
                         "Units: m, rad; W = console world, F = follower base.\n",
                         opt.layout, sessions.size(), d.episodes.size(), d.frames, opt.fps,
                         fmt::join(d.sides, "+")));
  std::error_code ec;
  fs::rename(tmp, out, ec);
  if (ec) {
    throw ExportError("export: cannot rename " + tmp.string() + " to " + out.string() + ": " +
                      ec.message());
  }
  cleanup.keep = true;
  return report;
}

}  // namespace openmaster::dataset
