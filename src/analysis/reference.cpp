#include "analysis/reference.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <regex>

#include "dataset/parquet.hpp"

namespace openmaster::analysis {

namespace fs = std::filesystem;
namespace pq = dataset::parquet;
using nlohmann::json;

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::vector<double> quantile_grid() {
  std::vector<double> q(101);
  for (std::size_t i = 0; i < q.size(); ++i) q[i] = static_cast<double>(i) / 100.0;
  return q;
}

json load_json_file(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw ReferenceError("reference: cannot read " + p.string());
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw ReferenceError("reference: " + p.string() + ": not JSON: " + e.what());
  }
}

// "{episode_chunk:03d}"-style fields of a LeRobot path template.
std::string fill_template(const std::string& tpl, const std::map<std::string, int64_t>& values,
                          const std::string& where) {
  std::string out;
  std::size_t i = 0;
  while (i < tpl.size()) {
    if (tpl[i] != '{') {
      out.push_back(tpl[i++]);
      continue;
    }
    const std::size_t e = tpl.find('}', i);
    if (e == std::string::npos) throw ReferenceError(where + ": unclosed '{' in '" + tpl + "'");
    const std::string field = tpl.substr(i + 1, e - i - 1);
    const std::size_t colon = field.find(':');
    const std::string name = field.substr(0, colon);
    const auto it = values.find(name);
    if (it == values.end()) {
      throw ReferenceError(where + ": '" + tpl + "' names {" + name + "}, which is not known");
    }
    int width = 0;
    if (colon != std::string::npos) {
      const std::string spec = field.substr(colon + 1);  // e.g. 03d
      width = std::atoi(spec.c_str());
    }
    out += fmt::format("{:0{}d}", it->second, width);
    i = e + 1;
  }
  return out;
}

// Where the Versius fields are in `action` and `observation.state`.
struct Slices {
  struct Hand {
    std::string side;
    std::array<std::size_t, 7> pose{};  // x y z qx qy qz qw
    std::size_t grip = 0, engaged = 0;
  };
  std::vector<Hand> hands;
  std::optional<std::size_t> scaling;
  std::string how;
};

std::optional<std::size_t> index_of(const json& names, const std::string& name) {
  if (!names.is_array()) return std::nullopt;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].is_string() && names[i].get<std::string>() == name) return i;
  }
  return std::nullopt;
}

Slices find_slices(const json& info, const fs::path& dir, std::vector<std::string>& notes) {
  Slices s;
  const json& an = info["features"]["action"]["names"];
  const json& sn = info["features"]["observation.state"]["names"];
  bool by_name = true;
  for (const char* side : {"left", "right"}) {
    Slices::Hand h;
    h.side = side;
    const char* fields[7] = {"x", "y", "z", "quat_x", "quat_y", "quat_z", "quat_w"};
    for (std::size_t k = 0; k < 7; ++k) {
      const auto i = index_of(an, std::string(fields[k]) + "_" + side);
      if (!i) by_name = false;
      h.pose[k] = i.value_or(0);
    }
    const auto g = index_of(an, std::string("pince_") + side);
    const auto e = index_of(sn, std::string("hapticengaged_") + side);
    if (!g || !e) by_name = false;
    h.grip = g.value_or(0);
    h.engaged = e.value_or(0);
    s.hands.push_back(h);
  }
  s.scaling = index_of(sn, "translationscaling");
  if (by_name) {
    s.how = "the features' element names in meta/info.json";
    return s;
  }
  // meta/modality.json (GR00T): named slices of state and action.
  const fs::path modality = dir / "meta/modality.json";
  if (fs::exists(modality)) {
    const json m = load_json_file(modality);
    auto start_of = [&](const char* group, const std::string& key) -> std::optional<std::size_t> {
      if (!m.contains(group) || !m[group].contains(key)) return std::nullopt;
      return m[group][key]["start"].get<std::size_t>();
    };
    bool ok = true;
    for (Slices::Hand& h : s.hands) {
      const auto p = start_of("action", h.side + "_position");
      const auto o = start_of("action", h.side + "_orientation");
      const auto g = start_of("action", h.side + "_gripper");
      if (!p || !o || !g) {
        ok = false;
        break;
      }
      for (std::size_t k = 0; k < 3; ++k) h.pose[k] = *p + k;
      for (std::size_t k = 0; k < 4; ++k) h.pose[3 + k] = *o + k;
      h.grip = *g;
    }
    const auto engaged = start_of("state", "haptic_engaged");
    if (ok && engaged) {
      s.hands[0].engaged = *engaged;
      s.hands[1].engaged = *engaged + 1;
      s.scaling = start_of("state", "translation_scaling");
      s.how = "meta/modality.json";
      return s;
    }
  }
  // The CMR table (versius.md §1.5–1.6).
  for (std::size_t h = 0; h < 2; ++h) {
    for (std::size_t k = 0; k < 7; ++k) s.hands[h].pose[k] = 13 * h + k;
    s.hands[h].grip = 13 * h + 10;
    s.hands[h].engaged = 16 + h;
  }
  s.scaling = 12;
  s.how = "the CMR table's indices (no element names or modality slices found)";
  notes.push_back("the Versius slices were not named in the dataset: " + s.how);
  return s;
}

// A recording being assembled: both hands' master series.
struct Building {
  std::string id;
  std::vector<int64_t> episodes;
  std::array<HandData, 2> hands;  // left, right
  std::vector<double> scaling;
  int64_t t_offset_ns = 0;  // where the next episode's time starts
  int64_t last_t_ns = -1;
};

double value_at(const pq::Column& c, std::size_t k) {
  return c.type == pq::Type::kFloat ? static_cast<double>(c.f32[k]) : c.f64[k];
}

}  // namespace

const std::array<const char*, kFiveMetrics>& five_metric_names() {
  static const std::array<const char*, kFiveMetrics> names = {
      "clutch releases per min", "hand re-centring per release (mm)", "share of time manipulating",
      "grip movements per engaged min", "handle angular speed (deg/s)"};
  return names;
}

FiveMetrics five_metrics(const OperatorMetrics& m) {
  return {m.clutch_releases_per_min, m.hand_recentring_m * 1e3, m.manipulating_share,
          m.grip_movements_per_engaged_min, m.handle_angular_speed_rad_s * kRadToDeg};
}

std::vector<FiveMetrics> window_metrics(const HandData& hand, const OperatorOptions& options,
                                        double window_s) {
  std::vector<FiveMetrics> out;
  const MasterSeries& m = hand.master;
  if (m.size() < 3 || window_s <= 0) return out;
  const auto w = static_cast<int64_t>(window_s * 1e9);
  std::size_t i = 0;
  for (int64_t start = m.t_ns.front(); start + w <= m.t_ns.back(); start += w) {
    while (i < m.size() && m.t_ns[i] < start) ++i;
    std::size_t j = i;
    while (j < m.size() && m.t_ns[j] < start + w) ++j;
    if (j - i < 3) continue;
    HandData part;
    part.side = hand.side;
    auto cut = [&](const auto& v) {
      return std::decay_t<decltype(v)>(v.begin() + static_cast<std::ptrdiff_t>(i),
                                       v.begin() + static_cast<std::ptrdiff_t>(j));
    };
    part.master.t_ns = cut(m.t_ns);
    part.master.p_W_m = cut(m.p_W_m);
    part.master.q_W = cut(m.q_W);
    part.master.grasp = cut(m.grasp);
    part.master.engaged = cut(m.engaged);
    out.push_back(five_metrics(operator_metrics(part, options)));
  }
  return out;
}

ReferenceHand reference_hand(const HandData& hand, const OperatorOptions& options,
                             double window_s) {
  ReferenceHand r;
  r.side = hand.side;
  const OperatorMetrics m = operator_metrics(hand, options);
  r.console_time_s = m.console_time_s;
  r.metrics = five_metrics(m);
  r.windows = window_metrics(hand, options, window_s);
  if (!m.hand_speed_m_s.empty()) {
    r.hand_speed_q = quantiles(m.hand_speed_m_s, quantile_grid());
    r.tip_speed_q = quantiles(m.tip_speed_m_s, quantile_grid());
  }
  return r;
}

namespace {

// An episode of the dataset: its data file and recording key.
struct Ep {
  int64_t index = 0;
  int64_t length = 0;
  std::string key;
  fs::path file;
};

// The import's state: the dataset's episodes, the recordings being built from them.
class Importer {
 public:
  Importer(const fs::path& dir, const json& info, const ImportOptions& options, ReferenceSet& set)
      : dir_(dir),
        info_(info),
        options_(options),
        set_(set),
        where_("reference import " + dir.string()),
        group_key_(options.group_key) {}

  void run(const Slices& slices) {
    slices_ = &slices;
    if (info_.value("codebase_version", "") != "v3.0") {
      read_episodes_v2();
    } else {
      read_episodes_v3();
    }
    if (eps_.empty()) throw ReferenceError(where_ + ": no episodes");
    if (group_key_.empty()) {
      set_.notes.push_back(
          "no recording key in meta/episodes (recording, session, procedure): each episode is a "
          "recording");
    } else {
      set_.notes.push_back("episodes grouped into recordings by meta/episodes '" + group_key_ +
                           "'");
    }
    set_.notes.push_back("Versius slices from " + slices.how);
    group();
    // Each data file once, row group by row group; rows go to their episode's recording.
    std::vector<fs::path> files;
    for (const Ep& ep : eps_) {
      if (std::find(files.begin(), files.end(), ep.file) == files.end()) files.push_back(ep.file);
    }
    for (const fs::path& f : files) {
      read_file(f);
      for (const Ep& ep : eps_) {
        if (ep.file != f) continue;
        const std::size_t b = recording_of_.at(ep.index);
        if (--episodes_left_[b] == 0) finish(b);
      }
    }
    if (nonfinite_ > 0) {
      set_.notes.push_back(fmt::format(
          "{} hand samples with non-finite values or a zero quaternion left out", nonfinite_));
    }
    for (const Ep& ep : eps_) {
      if (rows_of_[ep.index] != ep.length) {
        set_.notes.push_back(fmt::format("episode {}: {} rows in the data, meta/ says {}", ep.index,
                                         rows_of_[ep.index], ep.length));
      }
    }
    for (std::size_t b = 0; b < building_.size(); ++b) finish(b);  // (only what is left)
    for (auto& r : done_) set_.recordings.push_back(std::move(*r));
  }

 private:
  // v2.0 / v2.1: meta/episodes.jsonl, a data file per episode through data_path.
  void read_episodes_v2() {
    const fs::path& dir = dir_;
    const std::string& where = where_;
    std::string& group_key = group_key_;
    std::vector<Ep>& eps = eps_;
    const std::string data_path = info_.value("data_path", "");
    const int64_t chunks_size = info_.value("chunks_size", 1000);
    std::ifstream in(dir / "meta/episodes.jsonl");
    if (!in) throw ReferenceError(where + ": no meta/episodes.jsonl");
    std::size_t line_no = 0;
    for (std::string line; std::getline(in, line);) {
      ++line_no;
      if (line.empty()) continue;
      json e;
      try {
        e = json::parse(line);
      } catch (const json::exception& ex) {
        throw ReferenceError(
            fmt::format("{}: meta/episodes.jsonl line {}: {}", where, line_no, ex.what()));
      }
      Ep ep;
      ep.index = e.value("episode_index", int64_t{-1});
      ep.length = e.value("length", int64_t{0});
      if (group_key.empty()) {
        for (const char* k : {"recording", "session", "procedure"}) {
          if (e.contains(k)) group_key = k;
        }
      }
      if (!group_key.empty() && e.contains(group_key)) {
        ep.key = e[group_key].is_string() ? e[group_key].get<std::string>() : e[group_key].dump();
      }
      ep.file = dir / fill_template(
                          data_path,
                          {{"episode_chunk", ep.index / chunks_size}, {"episode_index", ep.index}},
                          where + ": data_path");
      eps.push_back(ep);
    }
  }

  // v3.0: meta/episodes/*.parquet, multi-episode data files named by chunk and file index.
  void read_episodes_v3() {
    const fs::path& dir = dir_;
    const std::string& where = where_;
    std::string& group_key = group_key_;
    std::vector<Ep>& eps = eps_;
    const std::string data_path = info_.value("data_path", "");
    std::vector<fs::path> files;
    if (fs::is_directory(dir / "meta/episodes")) {
      for (const auto& e : fs::recursive_directory_iterator(dir / "meta/episodes")) {
        if (e.path().extension() == ".parquet") files.push_back(e.path());
      }
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw ReferenceError(where + ": no meta/episodes/*.parquet");
    for (const fs::path& f : files) {
      const pq::Reader r = pq::Reader::open(f.string());
      auto col = [&](const char* name) {
        const auto i = r.find(name);
        if (!i) throw ReferenceError(where + ": " + f.string() + " has no column '" + name + "'");
        return r.read_column(*i);
      };
      const pq::Column ei = col("episode_index"), len = col("length"), ci = col("data/chunk_index"),
                       fi = col("data/file_index");
      std::optional<pq::Column> keycol;
      for (const char* k : {"recording", "session", "procedure"}) {
        if (group_key.empty() && r.find(k)) group_key = k;
      }
      if (!group_key.empty() && r.find(group_key)) keycol = r.read_column(*r.find(group_key));
      for (std::size_t k = 0; k < ei.i64.size(); ++k) {
        Ep ep;
        ep.index = ei.i64[k];
        ep.length = len.i64[k];
        if (keycol) {
          ep.key = keycol->type == pq::Type::kByteArray ? keycol->bytes[k]
                   : keycol->type == pq::Type::kInt64   ? std::to_string(keycol->i64[k])
                                                        : std::string();
        }
        ep.file =
            dir / fill_template(data_path, {{"chunk_index", ci.i64[k]}, {"file_index", fi.i64[k]}},
                                where + ": data_path");
        eps.push_back(ep);
      }
    }
  }

  // Recordings: the episodes of one key (each episode alone without a key).
  void group() {
    const std::string& group_key = group_key_;
    std::vector<Building>& building = building_;
    std::map<std::string, std::size_t> by_key;
    for (const Ep& ep : eps_) {
      const std::string key = group_key.empty() ? std::to_string(ep.index) : ep.key;
      auto [it, fresh] = by_key.try_emplace(key, building.size());
      if (fresh) {
        Building b;
        b.id = group_key.empty() ? fmt::format("episode {}", ep.index) : key;
        b.hands[0].side = "left";
        b.hands[1].side = "right";
        building.push_back(std::move(b));
      }
      building[it->second].episodes.push_back(ep.index);
    }

    for (std::size_t b = 0; b < building.size(); ++b) {
      for (int64_t e : building[b].episodes) recording_of_[e] = b;
    }
    done_.resize(building.size());
    episodes_left_.resize(building.size());
    for (std::size_t b = 0; b < building.size(); ++b) {
      episodes_left_[b] = building[b].episodes.size();
    }
  }

  void read_file(const fs::path& f) {
    const std::string& where = where_;
    if (!fs::exists(f)) throw ReferenceError(where + ": missing data file " + f.string());
    const pq::Reader r = pq::Reader::open(f.string());
    const auto ia = r.find("action"), is = r.find("observation.state"), it = r.find("timestamp"),
               ie = r.find("episode_index");
    if (!ia || !is || !it || !ie) {
      throw ReferenceError(where + ": " + f.string() +
                           ": needs columns action, observation.state, timestamp, episode_index");
    }
    for (const int c : {*ia, *is}) {
      const auto& spec = r.columns()[static_cast<std::size_t>(c)].spec;
      if (!spec.list || (spec.type != pq::Type::kFloat && spec.type != pq::Type::kDouble)) {
        throw ReferenceError(where + ": " + f.string() + ": column '" + spec.name +
                             "' is not a list of FLOAT or DOUBLE");
      }
    }
    for (int g = 0; g < r.num_row_groups(); ++g) {
      const pq::Column a = r.read_column(g, *ia), s = r.read_column(g, *is),
                       t = r.read_column(g, *it), e = r.read_column(g, *ie);
      if (e.type != pq::Type::kInt64) {
        throw ReferenceError(where + ": " + f.string() + ": episode_index is not INT64");
      }
      for (std::size_t row = 0; row < a.rows(); ++row) {
        const int64_t ep = e.i64[row];
        const auto rec = recording_of_.find(ep);
        if (rec == recording_of_.end()) continue;  // an episode meta/ does not list
        Building& b = building_[rec->second];
        add_row(b, ep, a, s, t, row, f, g);
      }
    }
  }

  // One row of a data file into its recording's two hands.
  void add_row(Building& b, int64_t ep, const pq::Column& a, const pq::Column& s,
               const pq::Column& t, std::size_t row, const fs::path& f, int g) {
    const Slices& slices = *slices_;
    const std::string& where = where_;
    const auto a0 = static_cast<std::size_t>(a.offsets[row]);
    const auto a1 = static_cast<std::size_t>(a.offsets[row + 1]);
    const auto s0 = static_cast<std::size_t>(s.offsets[row]);
    const auto s1 = static_cast<std::size_t>(s.offsets[row + 1]);
    const double ts = t.type == pq::Type::kFloat    ? static_cast<double>(t.f32[row])
                      : t.type == pq::Type::kDouble ? t.f64[row]
                                                    : 0.0;
    ++rows_of_[ep];
    // A new episode of this recording: its time starts after the last one's.
    if (rows_of_[ep] == 1 && b.last_t_ns >= 0) b.t_offset_ns = b.last_t_ns + 16'666'667;
    const int64_t t_ns = b.t_offset_ns + std::llround(ts * 1e9);
    b.last_t_ns = t_ns;
    if (slices.scaling && *slices.scaling < s1 - s0) {
      b.scaling.push_back(value_at(s, s0 + *slices.scaling));
    }
    for (std::size_t h = 0; h < 2; ++h) {
      const Slices::Hand& sl = slices.hands[h];
      double v[9];
      bool ok = sl.grip < a1 - a0 && sl.engaged < s1 - s0;
      for (std::size_t k = 0; ok && k < 7; ++k) {
        ok = sl.pose[k] < a1 - a0;
        if (ok) v[k] = value_at(a, a0 + sl.pose[k]);
      }
      if (!ok) {
        throw ReferenceError(
            fmt::format("{}: {}: row {} of row group {}: action[{}] / "
                        "observation.state[{}] too short for the slices",
                        where, f.string(), row, g, a1 - a0, s1 - s0));
      }
      v[7] = value_at(a, a0 + sl.grip);
      v[8] = value_at(s, s0 + sl.engaged);
      if (!std::all_of(v, v + 9, [](double x) { return std::isfinite(x); })) {
        ++nonfinite_;
        continue;
      }
      MasterSeries& m = b.hands[h].master;
      Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
      if (q.norm() < 0.5) {
        ++nonfinite_;
        continue;
      }
      q.normalize();
      m.t_ns.push_back(t_ns);
      m.publish_ns.push_back(t_ns);
      m.seq.push_back(static_cast<uint32_t>(m.t_ns.size()));
      m.p_W_m.emplace_back(v[0], v[1], v[2]);
      m.q_W.push_back(q);
      m.grasp.push_back(std::clamp(v[7], 0.0, 1.0));
      m.engaged.push_back(v[8] > 0.5 ? 1 : 0);
      m.flags.push_back(0x0F);
    }
  }

  // A recording's metrics once its every episode has been read; its series are then freed, so
  // memory holds one recording at a time (plus those whose episodes are still to come).
  void finish(std::size_t bi) {
    if (done_[bi]) return;
    std::vector<Building>& building = building_;
    ReferenceSet& set = set_;
    const ImportOptions& options = options_;
    Building& b = building[bi];
    ReferenceRecording rec;
    rec.id = b.id;
    rec.episodes = b.episodes;
    if (!b.scaling.empty()) {
      std::vector<double> sc = b.scaling;
      std::nth_element(sc.begin(), sc.begin() + static_cast<std::ptrdiff_t>(sc.size() / 2),
                       sc.end());
      rec.translation_scaling = sc[sc.size() / 2];
      const auto [lo, hi] = std::minmax_element(b.scaling.begin(), b.scaling.end());
      if (*hi - *lo > 1e-6) {
        set.notes.push_back(
            fmt::format("{}: translation scaling changes ({} … {}); tip speeds use "
                        "its median {}",
                        b.id, *lo, *hi, rec.translation_scaling));
      }
    }
    OperatorOptions opt = options.operator_side;
    opt.motion_scale = rec.translation_scaling > 0 ? rec.translation_scaling : 1.0;
    for (HandData& h : b.hands) {
      if (h.master.size() >= 3) rec.hands.push_back(reference_hand(h, opt, options.window_s));
      h = HandData{};
    }
    b.scaling = {};
    done_[bi] = std::move(rec);
  }

  const fs::path& dir_;
  const json& info_;
  const ImportOptions& options_;
  ReferenceSet& set_;
  const std::string where_;
  std::string group_key_;
  const Slices* slices_ = nullptr;
  std::vector<Ep> eps_;
  std::vector<Building> building_;
  std::map<int64_t, std::size_t> recording_of_;
  std::vector<std::optional<ReferenceRecording>> done_;
  std::vector<std::size_t> episodes_left_;
  std::map<int64_t, int64_t> rows_of_;
  uint64_t nonfinite_ = 0;
};

}  // namespace

ReferenceSet import_versius_reference(const fs::path& dir, const ImportOptions& options) {
  const fs::path info_path = dir / "meta/info.json";
  if (!fs::exists(info_path)) {
    throw ReferenceError("reference import " + dir.string() +
                         ": no meta/info.json (not a LeRobot dataset)");
  }
  const json info = load_json_file(info_path);
  const std::string where = "reference import " + dir.string();
  const std::string version = info.value("codebase_version", "");
  if (version != "v2.0" && version != "v2.1" && version != "v3.0") {
    throw ReferenceError(where + ": codebase_version '" + version + "' (v2.0, v2.1 or v3.0)");
  }
  for (const char* f : {"action", "observation.state"}) {
    if (!info["features"].contains(f)) {
      throw ReferenceError(where + ": meta/info.json has no feature '" + std::string(f) + "'");
    }
  }
  ReferenceSet set;
  set.source = dir.string();
  set.kind = "open-h versius";
  set.window_s = options.window_s;
  const Slices slices = find_slices(info, dir, set.notes);
  Importer(dir, info, options, set).run(slices);
  return set;
}

json to_json(const ReferenceSet& set) {
  json recs = json::array();
  for (const ReferenceRecording& r : set.recordings) {
    json hands = json::array();
    for (const ReferenceHand& h : r.hands) {
      json windows = json::array();
      for (const FiveMetrics& w : h.windows) windows.push_back(w);
      hands.push_back({{"side", h.side},
                       {"console_time_s", h.console_time_s},
                       {"metrics", h.metrics},
                       {"windows", windows},
                       {"hand_speed_quantiles_m_s", h.hand_speed_q},
                       {"tip_speed_quantiles_m_s", h.tip_speed_q}});
    }
    recs.push_back({{"id", r.id},
                    {"episodes", r.episodes},
                    {"translation_scaling", r.translation_scaling},
                    {"hands", hands}});
  }
  std::vector<std::string> names(five_metric_names().begin(), five_metric_names().end());
  return {{"format", "openmaster-reference"},
          {"version", 1},
          {"source", set.source},
          {"kind", set.kind},
          {"window_s", set.window_s},
          {"metric_names", names},
          {"quantiles", "0, 0.01, …, 1"},
          {"notes", set.notes},
          {"recordings", recs}};
}

ReferenceSet reference_from_json(const json& doc, const std::string& where) {
  if (doc.value("format", "") != "openmaster-reference" || doc.value("version", 0) != 1) {
    throw ReferenceError(where + ": not an OpenMaster reference file (format, version 1)");
  }
  ReferenceSet set;
  try {
    set.source = doc.value("source", "");
    set.kind = doc.value("kind", "");
    set.window_s = doc.value("window_s", 120.0);
    set.notes = doc.value("notes", std::vector<std::string>{});
    for (const json& r : doc.at("recordings")) {
      ReferenceRecording rec;
      rec.id = r.at("id").get<std::string>();
      rec.episodes = r.value("episodes", std::vector<int64_t>{});
      rec.translation_scaling = r.value("translation_scaling", 1.0);
      for (const json& h : r.at("hands")) {
        ReferenceHand hand;
        hand.side = h.at("side").get<std::string>();
        hand.console_time_s = h.value("console_time_s", 0.0);
        hand.metrics = h.at("metrics").get<FiveMetrics>();
        for (const json& w : h.at("windows")) hand.windows.push_back(w.get<FiveMetrics>());
        hand.hand_speed_q = h.at("hand_speed_quantiles_m_s").get<std::vector<double>>();
        hand.tip_speed_q = h.at("tip_speed_quantiles_m_s").get<std::vector<double>>();
        rec.hands.push_back(std::move(hand));
      }
      set.recordings.push_back(std::move(rec));
    }
  } catch (const json::exception& e) {
    throw ReferenceError(where + ": " + e.what());
  }
  return set;
}

void write_reference(const ReferenceSet& set, const fs::path& file) {
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream o(tmp);
    o << to_json(set).dump(1) << "\n";
    if (!o) throw ReferenceError("reference: cannot write " + tmp.string());
  }
  fs::rename(tmp, file);
}

ReferenceSet read_reference(const fs::path& file) {
  return reference_from_json(load_json_file(file), file.string());
}

ReferenceComparison compare_to_reference(const SessionAnalysis& session, const ReferenceSet& set,
                                         const std::vector<std::vector<FiveMetrics>>* windows) {
  ReferenceComparison cmp;
  cmp.recordings = set.recordings.size();
  const auto& names = five_metric_names();
  std::array<std::vector<double>, kFiveMetrics> values, window_values;
  std::vector<double> pooled_hand, pooled_tip;
  for (const ReferenceRecording& r : set.recordings) {
    for (const ReferenceHand& h : r.hands) {
      for (std::size_t k = 0; k < kFiveMetrics; ++k) {
        values[k].push_back(h.metrics[k]);
        for (const FiveMetrics& w : h.windows) window_values[k].push_back(w[k]);
      }
      if (!h.hand_speed_q.empty()) {
        cmp.reference_hand_speed.push_back(h.hand_speed_q);
        cmp.reference_tip_speed.push_back(h.tip_speed_q);
        pooled_hand.insert(pooled_hand.end(), h.hand_speed_q.begin(), h.hand_speed_q.end());
        pooled_tip.insert(pooled_tip.end(), h.tip_speed_q.begin(), h.tip_speed_q.end());
      }
    }
  }
  // The pooled curve: every recording's quantiles together, each recording weighing the same.
  if (!pooled_hand.empty()) {
    cmp.pooled_hand_speed = quantiles(pooled_hand, quantile_grid());
    cmp.pooled_tip_speed = quantiles(pooled_tip, quantile_grid());
  }
  std::array<ReferenceStats, kFiveMetrics> ref, ref_windows;
  for (std::size_t k = 0; k < kFiveMetrics; ++k) {
    ref[k] = reference_stats(values[k]);
    ref_windows[k] = reference_stats(window_values[k]);
  }
  for (std::size_t h = 0; h < session.hands.size(); ++h) {
    const HandAnalysis& hand = session.hands[h];
    if (!hand.has_master) continue;
    HandComparison hc;
    hc.side = hand.side;
    const FiveMetrics own = five_metrics(hand.operator_side);
    for (std::size_t k = 0; k < kFiveMetrics; ++k) {
      MetricComparison m;
      m.name = names[k];
      m.value = own[k];
      m.reference = ref[k];
      m.reference_windows = ref_windows[k];
      m.z = normalise(m.value, m.reference);
      if (windows != nullptr && h < windows->size()) {
        std::vector<double> w;
        for (const FiveMetrics& x : (*windows)[h]) w.push_back(x[k]);
        m.session_windows = reference_stats(w);
        m.session_windows_z = {normalise(m.session_windows.q1, ref[k]),
                               normalise(m.session_windows.median, ref[k]),
                               normalise(m.session_windows.q3, ref[k])};
      }
      hc.metrics.push_back(m);
    }
    if (cmp.hands.empty()) cmp.metrics = hc.metrics;  // the first hand, as before
    cmp.hands.push_back(std::move(hc));
  }
  return cmp;
}

ReferenceComparison compare_to_reference(const SessionAnalysis& session,
                                         const std::vector<SessionAnalysis>& references) {
  ReferenceSet set;
  set.kind = "openmaster recordings";
  for (const SessionAnalysis& a : references) {
    ReferenceRecording rec;
    for (const HandAnalysis& h : a.hands) {
      if (!h.has_master) continue;
      ReferenceHand hand;
      hand.side = h.side;
      hand.console_time_s = h.operator_side.console_time_s;
      hand.metrics = five_metrics(h.operator_side);
      if (!h.operator_side.hand_speed_m_s.empty()) {
        hand.hand_speed_q = quantiles(h.operator_side.hand_speed_m_s, quantile_grid());
        hand.tip_speed_q = quantiles(h.operator_side.tip_speed_m_s, quantile_grid());
      }
      rec.hands.push_back(std::move(hand));
    }
    set.recordings.push_back(std::move(rec));
  }
  return compare_to_reference(session, set);
}

}  // namespace openmaster::analysis
