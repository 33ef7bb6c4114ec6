#pragma once
// Reference sets for the operator-side metrics (versius.md §3): clinical recordings imported from
// an Open-H CMR Versius LeRobot dataset (`openmaster reference import DIR`), or OpenMaster
// recordings analysed. A reference set holds, per recording and hand, the five metrics over the
// whole recording and over each 2-minute window, and the hand-speed and commanded tip-speed
// distributions (as 101 quantiles, 0 … 1 in steps of 0.01) — a compact file that
// `analyze --reference FILE` reads instead of the dataset.
//
// Import: the Versius `action` and `observation.state` slices are found by the features' element
// names in meta/info.json (x_left … pince_right, hapticengaged_left/right, translationscaling),
// else by meta/modality.json, else at the CMR table's indices (versius.md §1.5–1.6); which one was
// used is in the notes. Episodes are grouped into recordings by a recording key of
// meta/episodes (`recording`, `session`, `procedure`) where there is one; otherwise each episode
// is a recording, and the notes say so. Per hand the master series is the action's position,
// orientation and grip (pince), engaged = hapticengaged; the same OperatorMetrics code as for a
// console session computes the metrics, with the recording's median translation scaling as the
// tip-speed scale.

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/report.hpp"

namespace openmaster::analysis {

class ReferenceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr std::size_t kFiveMetrics = 5;
using FiveMetrics = std::array<double, kFiveMetrics>;
// Names as in the report and summary.json ("clutch releases per min", …).
const std::array<const char*, kFiveMetrics>& five_metric_names();
FiveMetrics five_metrics(const OperatorMetrics& m);

struct ReferenceHand {
  std::string side;
  double console_time_s = 0.0;
  FiveMetrics metrics{};
  std::vector<FiveMetrics> windows;  // per full 2-minute window
  std::vector<double> hand_speed_q;  // 101 quantiles, m/s (empty: no engaged motion)
  std::vector<double> tip_speed_q;   // 101 quantiles, m/s
};

struct ReferenceRecording {
  std::string id;
  std::vector<int64_t> episodes;  // episode indices it was made of (imported sets)
  double translation_scaling = 1.0;
  std::vector<ReferenceHand> hands;
};

struct ReferenceSet {
  std::string source;  // the dataset directory or the recordings' directory
  std::string kind;    // "open-h versius" or "openmaster recordings"
  double window_s = 120.0;
  std::vector<ReferenceRecording> recordings;
  std::vector<std::string> notes;
};

struct ImportOptions {
  double window_s = 120.0;
  std::string group_key;          // meta/episodes key grouping episodes into recordings ("": auto)
  OperatorOptions operator_side;  // motion_scale is replaced by each recording's scaling
};

// A LeRobot dataset directory (v2.0/v2.1 per-episode files or v3.0 multi-episode files).
ReferenceSet import_versius_reference(const std::filesystem::path& dir,
                                      const ImportOptions& options = {});
// OpenMaster recordings already analysed (their hands' operator metrics), with the windows
// computed from the series when given.
ReferenceHand reference_hand(const HandData& hand, const OperatorOptions& options,
                             double window_s = 120.0);

nlohmann::json to_json(const ReferenceSet& set);
ReferenceSet reference_from_json(const nlohmann::json& doc, const std::string& where);
void write_reference(const ReferenceSet& set, const std::filesystem::path& file);
ReferenceSet read_reference(const std::filesystem::path& file);

// The five metrics of every hand with data in `session` against the set (per hand: value,
// median, IQR, z), with the reference windows' spread and the session's own over its 2-minute
// windows (`session_windows`: per hand, from the series), and the references' speed curves.
ReferenceComparison compare_to_reference(
    const SessionAnalysis& session, const ReferenceSet& set,
    const std::vector<std::vector<FiveMetrics>>* session_windows = nullptr);

// The five metrics over each full window of `window_s` of a hand's series.
std::vector<FiveMetrics> window_metrics(const HandData& hand, const OperatorOptions& options,
                                        double window_s);

}  // namespace openmaster::analysis
