#pragma once
// Tip-tracking metrics (paper §IV-A, Fig. 7): error between the commanded tip target and the
// measured tip, both in the follower base frame F, raw and after removing the best-aligning delay,
// on samples whose commanded tip speed exceeds a threshold (2 mm/s).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace openmaster::analysis {

// A sampled 3-D trajectory; t_ns strictly increasing.
struct Trajectory {
  std::vector<int64_t> t_ns;
  std::vector<Eigen::Vector3d> p_m;  // m
  [[nodiscard]] std::size_t size() const { return t_ns.size(); }
  void push(int64_t t, const Eigen::Vector3d& p) {
    t_ns.push_back(t);
    p_m.push_back(p);
  }
  void reserve(std::size_t n) {
    t_ns.reserve(n);
    p_m.reserve(n);
  }
};

// A sampled angle (e.g. the instrument roll), rad, as views of its series; t_ns increasing. Only
// the first min(t_ns.size(), rad.size()) samples are used.
struct AngleSeries {
  std::span<const int64_t> t_ns;
  std::span<const double> rad;
};

struct ErrorStats {
  std::size_t count = 0;
  double mean = 0.0;
  double median = 0.0;
  double p95 = 0.0;
  double max = 0.0;
};
// Statistics of a set of values (copy sorted internally). Empty → all zero.
ErrorStats error_stats(std::vector<double> values);
// Sorts ascending: the order std::sort gives (for a long series, a radix sort on the values'
// bits, which orders −0 before +0 and puts NaNs at the ends by sign).
void sort_values(std::vector<double>& values);
// Linear-interpolated percentile, q in [0, 1], of sorted values.
double percentile_sorted(const std::vector<double>& sorted, double q);

struct TrackingOptions {
  double min_speed_m_s = 0.002;  // samples with commanded speed above this count
  double min_delay_s = 0.0;      // delay search range
  double max_delay_s = 0.6;
  double coarse_step_s = 0.005;    // coarse grid, then golden-section refinement to 0.05 ms
  int coarse_stride = 5;           // the coarse grid uses every n-th measured sample (a 1 kHz
                                   // follower at 200 Hz, the commanded rate); refinement uses all
  int64_t t_begin_ns = INT64_MIN;  // evaluation window on the measured time axis
  int64_t t_end_ns = INT64_MAX;
};

struct TrackingResult {
  double delay_s = 0.0;  // measured(t) ≈ commanded(t − delay)
  ErrorStats raw;        // |measured(t) − commanded(t)|, m
  ErrorStats aligned;    // |measured(t) − commanded(t − delay)|, m
};

// Evaluates errors for one delay (s): per-sample errors of every measured sample in the window
// whose aligned commanded speed exceeds the threshold.
// If `times` is given, it receives the measured-sample time of each error.
std::vector<double> aligned_errors(const Trajectory& commanded, const Trajectory& measured,
                                   double delay_s, const TrackingOptions& options,
                                   std::vector<int64_t>* times = nullptr);
// The same errors without storing them: fn(measured-sample time ns, error m) for each, in order.
void for_each_aligned_error(const Trajectory& commanded, const Trajectory& measured, double delay_s,
                            const TrackingOptions& options,
                            const std::function<void(int64_t, double)>& fn);

// Finds the delay minimising the mean aligned error, at sub-sample resolution.
TrackingResult analyze_tracking(const Trajectory& commanded, const Trajectory& measured,
                                const TrackingOptions& options = {});
// The same for an angle (errors |measured − commanded|, rad; the speed threshold in rad/s): the
// result of tracking the 3-vectors (angle, 0, 0), value for value, without building them.
TrackingResult analyze_angle_tracking(const AngleSeries& commanded, const AngleSeries& measured,
                                      const TrackingOptions& options = {});

}  // namespace openmaster::analysis
