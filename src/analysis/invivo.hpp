#pragma once
// The paper's in-vivo analysis beyond the normalised metrics (§IV-B, §V), per hand:
//  - stalls: the measured tip frozen while the master and target streams go on (the follower
//    stopped answering or moving); each interval is reported and left out of the tracking
//    figures and of the residual against tip speed;
//  - re-anchoring: of the valid clutch releases, those whose instrument drifted < 1 mm while
//    released;
//  - a representative release: the valid release of median hand repositioning, with its trace
//    (hand and tip displacement from the release, 0.5 s either side);
//  - the tracking residual against the commanded tip speed, by speed bin;
//  - roll use per engagement: the commanded roll's range and the share of time it turned faster
//    than 5 °/s;
//  - grasp stability: the share of the 1-s windows spent engaged in which the grip-movement count
//    (the operator metrics' Schmitt trigger) did not change.

#include <cstdint>
#include <string>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/series.hpp"
#include "analysis/tracking.hpp"

namespace openmaster::analysis {

struct StallInterval {
  int64_t t_begin_ns = 0, t_end_ns = 0;
  double target_motion_m = 0.0;  // how far the target moved meanwhile
};
struct StallOptions {
  double min_duration_s = 0.25;        // a frozen tip shorter than this is not a stall
  double frozen_m = 1e-6;              // "frozen": within this of where it froze
  double min_target_motion_m = 0.001;  // and the target moved at least this meanwhile
  double max_stream_gap_s = 0.05;      // while master and target samples kept coming
};
std::vector<StallInterval> detect_stalls(const HandData& hand, const StallOptions& options = {});
// The measured trajectory without the samples inside the intervals.
Trajectory without_intervals(const Trajectory& t, const std::vector<StallInterval>& stalls);

struct ReleaseTrace {
  int release = -1;             // index into the releases (−1: none valid)
  std::vector<double> t_s;      // from the release
  std::vector<double> hand_mm;  // |p_W(t) − p_W(release)|
  std::vector<double> tip_mm;   // |tip(t) − tip(release)|
  double engage_s = 0.0;        // re-engagement, from the release
};

struct SpeedBin {
  double lo_mm_s = 0.0, hi_mm_s = 0.0;
  ErrorStats residual_m;
};

struct RollEngagement {
  double t_begin_s = 0.0;  // from the first master sample
  double duration_s = 0.0;
  double range_deg = 0.0;
  double active_share = 0.0;  // share of its time with |roll rate| > 5 °/s
};

struct InVivo {
  std::vector<StallInterval> stalls;
  std::size_t valid_releases = 0, reanchored_under_1mm = 0;
  ReleaseTrace representative;
  std::vector<SpeedBin> residual_by_speed;
  std::vector<RollEngagement> roll;
  std::size_t grasp_windows = 0, grasp_stable_windows = 0;
};

InVivo in_vivo(const HandData& hand, const std::vector<ReleaseEvent>& releases,
               const TrackingResult& tracking, const std::vector<StallInterval>& stalls,
               const OperatorOptions& operator_options, const TrackingOptions& tracking_options);

}  // namespace openmaster::analysis
