#pragma once
// Session metrics (paper §IV–V; operator-side metric definitions: versius.md §3).

#include <string>
#include <vector>

#include "analysis/series.hpp"
#include "analysis/tracking.hpp"

namespace openmaster::analysis {

// --- Clutch re-anchoring (Fig. 7c, 8a–c) ---
struct ReleaseEvent {
  int64_t t_release_ns = 0;                  // engaged 1 → 0
  int64_t t_engage_ns = 0;                   // engaged 0 → 1
  double hand_repositioning_m = 0.0;         // ‖p_W(t_on) − p_W(t_off)‖
  double instrument_motion_release_m = 0.0;  // max ‖tip(t) − tip(t_off)‖ while released
  double reengage_jump_m = 0.0;              // ‖target after engagement − target before‖
  double instrument_motion_after_m = 0.0;    // ‖tip(t_on + window) − tip(t_on)‖
  double pedal_latency_s = -1.0;  // pedal edge → engagement change (−1: no pedal data)
  bool excluded = false;          // cut by a fault or the end of the recording
  std::string excluded_why;
};
struct ClutchOptions {
  double after_window_s = 0.5;  // "right after re-engagement"
  double min_interval_s = 0.1;  // debounce of engagement edges
};
std::vector<ReleaseEvent> clutch_releases(const HandData& hand, const ClutchOptions& options = {});

// --- Timing (Fig. 7d) ---
struct StreamTiming {
  std::size_t samples = 0;
  double largest_gap_s = 0.0;
  std::size_t gaps_over_20ms = 0;
  // From sequence numbers:
  uint64_t expected = 0;  // last − first + 1
  uint64_t lost = 0;
  uint64_t duplicated = 0;
  uint64_t reordered = 0;
};
StreamTiming stream_timing(const std::vector<int64_t>& t_ns, const std::vector<uint32_t>* seq);
// Dead time from MasterState publication to the target update it produced, s (one per target).
std::vector<double> dead_times_s(const HandData& hand);

// --- Wrist (Fig. 4) ---
struct WristSummary {
  double duty = 0.0;           // share of samples with |i| above the flow threshold (either axis)
  double copper_loss_w = 0.0;  // mean total copper loss of both axes, W
  double max_temp_c = 0.0;
  std::size_t protection_events = 0;  // transitions into cut-off
};
WristSummary wrist_summary(const WristSeries& wrist, double flow_threshold_a = 0.05);

// --- Operator-side metrics (versius.md §3) ---
struct OperatorMetrics {
  double clutch_releases_per_min = 0.0;
  double hand_recentring_m = 0.0;   // median over releases
  double manipulating_share = 0.0;  // engaged time / console time
  double grip_movements_per_engaged_min = 0.0;
  double handle_angular_speed_rad_s = 0.0;  // median over engaged samples
  double console_time_s = 0.0;
  double engaged_time_s = 0.0;
  std::size_t releases = 0;
  std::vector<double> hand_speed_m_s;  // engaged samples, filtered
  std::vector<double> tip_speed_m_s;   // commanded tip speed (hand speed × scale), engaged
};
struct OperatorOptions {
  double grip_delta = 0.15;         // Schmitt-trigger excursion, fraction of full range
  double speed_window_s = 0.05;     // central difference half-window for speeds
  double motion_scale = 1.0 / 3.0;  // tip speed = hand speed × scale
  double min_interval_s = 0.1;      // release debounce
};
OperatorMetrics operator_metrics(const HandData& hand, const OperatorOptions& options = {});
// When each grip movement of operator_metrics() was counted (master stamps, ns).
std::vector<int64_t> grip_movement_times(const MasterSeries& master, double grip_delta);

// --- Normalisation against a reference set (versius.md §3.7) ---
struct ReferenceStats {
  double median = 0.0, q1 = 0.0, q3 = 0.0;
  std::size_t n = 0;
};
ReferenceStats reference_stats(std::vector<double> values);
// (x − median) / IQR; 0 when the IQR is 0.
double normalise(double x, const ReferenceStats& ref);

// Empirical CDF at the given quantiles (e.g. 0.01 … 0.99).
std::vector<double> quantiles(std::vector<double> values, const std::vector<double>& qs);

}  // namespace openmaster::analysis
