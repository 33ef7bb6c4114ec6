#pragma once
// Whole-session analysis: every metric per hand, the summary.json document, a terminal table and a
// self-contained HTML report with SVG plots.

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "analysis/invivo.hpp"
#include "analysis/metrics.hpp"
#include "analysis/series.hpp"
#include "analysis/task.hpp"
#include "analysis/tracking.hpp"

namespace openmaster::analysis {

struct AnalysisOptions {
  TrackingOptions tracking;
  StallOptions stalls;
  ClutchOptions clutch;
  OperatorOptions operator_side;
  double roll_rate_min_rad_s = 5.0 * 3.14159265358979323846 / 180.0;  // 5 °/s
};

struct SegmentTracking {
  std::string label;
  TrackingResult result;
};

struct HandAnalysis {
  std::string side;
  bool has_master = false;
  bool has_follower = false;
  bool has_wrist = false;
  TrackingResult tracking;                // whole session, engaged motion
  std::vector<SegmentTracking> segments;  // per motion segment (delay fixed to the session's)
  TrackingResult roll;                    // roll error (1-D), rad
  ErrorStats rcm_deviation_m;
  double rcm_deviation_p99_m = 0.0;
  std::vector<ReleaseEvent> releases;
  StreamTiming master_timing;    // the console's published MasterState stream
  bool has_received = false;     // the follower side recorded what it received
  StreamTiming received_timing;  // MasterStates the follower side received (after the link)
  StreamTiming target_timing;
  StreamTiming follower_timing;
  std::vector<double> dead_time_s;
  ErrorStats dead_time;
  WristSummary wrist;
  OperatorMetrics operator_side;
  InVivo in_vivo;  // stalls (left out of `tracking`), re-anchoring, roll use, grasp stability, …
};

struct SessionAnalysis {
  std::vector<HandAnalysis> hands;
  std::vector<std::string> notes;
  double true_follower_lag_s = -1.0;
  bool has_task = false;  // a practice-scene recording: task metrics (analysis/task.hpp)
  TaskMetrics task;
};

SessionAnalysis analyze_session(const SessionData& data, const AnalysisOptions& options = {});
// One hand of analyze_session() (the hands are analysed independently; the roll's delay search
// runs on a second thread beside the tip's).
HandAnalysis analyze_hand(const HandData& hand, const AnalysisOptions& options = {});

// Operator-side metrics against a reference set (versius.md §3.7; analysis/reference.hpp).
struct MetricComparison {
  std::string name;
  double value = 0.0;
  ReferenceStats reference;
  double z = 0.0;                             // (value − median)/IQR
  ReferenceStats reference_windows;           // the reference's 2-minute windows
  ReferenceStats session_windows;             // this hand's own 2-minute windows (n = 0: none)
  std::array<double, 3> session_windows_z{};  // their q1, median, q3 normalised
};
struct HandComparison {
  std::string side;
  std::vector<MetricComparison> metrics;
};
struct ReferenceComparison {
  std::size_t recordings = 0;
  std::vector<MetricComparison> metrics;  // the first hand with data (= hands[0].metrics)
  std::vector<HandComparison> hands;      // every hand with data
  std::vector<std::vector<double>> reference_hand_speed;  // per reference recording and hand
  std::vector<std::vector<double>> reference_tip_speed;
  std::vector<double> pooled_hand_speed, pooled_tip_speed;  // 101 quantiles, m/s
};
// The five metrics of every hand with data in `session`, against every hand of each reference
// recording (analysed OpenMaster recordings; no windows).
ReferenceComparison compare_to_reference(const SessionAnalysis& session,
                                         const std::vector<SessionAnalysis>& references);

nlohmann::json to_json(const SessionAnalysis& analysis,
                       const ReferenceComparison* reference = nullptr);
std::string render_table(const SessionAnalysis& analysis);
std::string render_html(const SessionAnalysis& analysis, const SessionData& data,
                        const std::string& title, const ReferenceComparison* reference = nullptr);
// render_html() in parts, for a caller that holds one hand's series at a time: each hand's
// section (it uses only reference->reference_hand_speed), then the page around them.
std::string render_hand_html(const HandAnalysis& analysis, const HandData& data,
                             const ReferenceComparison* reference = nullptr);
std::string assemble_html(const SessionAnalysis& analysis, const std::vector<std::string>& hands,
                          const std::string& title, const ReferenceComparison* reference = nullptr);

}  // namespace openmaster::analysis
