#pragma once
// Task metrics of a practice-scene recording (SessionData::practice), computed from the recorded
// channels alone, so that `analyze` gives them for any practice session (scripted or a person's):
//
//   jaw closure      an arm's jaw command falls below kClosedRad after having been above kOpenRad
//   grasp attempt    a closure with the grip point within kNearM of a piece's centre; it succeeds
//                    when that piece is then held (both jaws on it) and lifted kLiftedM above its
//                    resting height before the jaws open again
//   drop             a held piece, lifted kDropHeightM or more, leaves the jaws while the jaw
//   command
//                    is still closed
//   pick-and-place   per piece that was ever grasped: completed when, after a lift of
//                    kCarriedM or more, it comes to rest in the target zone (its in-target flag);
//                    time = from its first grasp attempt to then
//   retraction       completed when the sac's largest displacement reaches the scene's
//                    retraction target; time = from the first tissue contact (any instrument,
//                    force > kContactN) to then; force_ok = no tissue force above the threshold
//                    from the start to the end of that contact (0.2 s without force after it)
//   tissue force     peak and mean (over samples in contact) of the larger of the arms' forces;
//                    time over the scene's threshold
//   collisions       rising edges of "an instrument touches the other one" (either arm)
// Times are seconds from the first practice sample.

#include <string>
#include <vector>

#include "analysis/series.hpp"

namespace openmaster::analysis {

inline constexpr double kOpenRad = 0.2;        // rad, jaw command "open"
inline constexpr double kClosedRad = 0.05;     // rad, jaw command "closed"
inline constexpr double kNearM = 0.012;        // m
inline constexpr double kLiftedM = 0.010;      // m
inline constexpr double kDropHeightM = 0.005;  // m
inline constexpr double kCarriedM = 0.020;     // m, "lifted ≥ 2 cm"
inline constexpr double kContactN = 0.05;      // N

struct TaskRecord {
  std::string name;  // "pick_and_place" | "retraction"
  std::string arm;   // the arm that did it ("right"/"left"; pick-and-place: the grasping arm)
  int piece = -1;    // pick-and-place
  bool completed = false;
  double started_s = -1.0;    // first attempt (pick-and-place) or first tissue contact
  double completed_s = -1.0;  // −1: not completed
  int attempts = 0;
  double max_lift_m = 0.0;          // pick-and-place: highest lift above the resting height
  double max_displacement_m = 0.0;  // retraction
  double peak_force_n = 0.0;        // retraction: over its contact (or the session if never done)
  bool force_ok = true;             // retraction: never above the threshold over its contact
  [[nodiscard]] double time_s() const { return completed ? completed_s - started_s : -1.0; }
};

struct TaskMetrics {
  std::vector<TaskRecord> tasks;
  int completed = 0;
  int grasp_attempts = 0;
  int grasp_successes = 0;
  int objects_dropped = 0;
  double tissue_force_peak_n = 0.0;
  double tissue_force_mean_n = 0.0;  // over samples in contact
  double time_over_threshold_s = 0.0;
  double force_threshold_n = 0.0;
  double retraction_target_m = 0.0;
  int instrument_collisions = 0;
  std::vector<std::string> arms;  // per arm (same order as jaw_closures)
  std::vector<int> jaw_closures;
  // For the report's plot: the larger tissue force and the sac's displacement at ≤ 10 Hz.
  std::vector<double> plot_t_s, plot_force_n, plot_displacement_m;
};

// Throws nothing; an empty PracticeData gives empty metrics.
TaskMetrics analyze_task(const PracticeData& practice);

}  // namespace openmaster::analysis
