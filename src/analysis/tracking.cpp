#include "analysis/tracking.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace openmaster::analysis {

double percentile_sorted(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double f = pos - static_cast<double>(lo);
  return sorted[lo] + f * (sorted[hi] - sorted[lo]);
}

ErrorStats error_stats(std::vector<double> values) {
  ErrorStats s;
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.count = values.size();
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
  s.median = percentile_sorted(values, 0.5);
  s.p95 = percentile_sorted(values, 0.95);
  s.max = values.back();
  return s;
}

namespace {

// Position and speed of a trajectory at time t (linear interpolation; speed of the segment).
// Returns false outside the sampled range.
bool sample_at(const Trajectory& tr, double t_ns, Eigen::Vector3d& p, double& speed,
               std::size_t& hint) {
  const auto& t = tr.t_ns;
  if (t.size() < 2 || t_ns < static_cast<double>(t.front()) ||
      t_ns > static_cast<double>(t.back())) {
    return false;
  }
  // Advance the hint (queries come in increasing time order).
  if (hint >= t.size() - 1 || static_cast<double>(t[hint]) > t_ns) hint = 0;
  while (hint + 1 < t.size() - 1 && static_cast<double>(t[hint + 1]) <= t_ns) ++hint;
  if (static_cast<double>(t[hint + 1]) < t_ns) {
    const auto it = std::upper_bound(t.begin(), t.end(), static_cast<int64_t>(t_ns));
    hint = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - t.begin() - 1));
    hint = std::min(hint, t.size() - 2);
  }
  const double t0 = static_cast<double>(t[hint]);
  const double t1 = static_cast<double>(t[hint + 1]);
  const double dt = t1 - t0;
  const double f = dt > 0 ? (t_ns - t0) / dt : 0.0;
  const Eigen::Vector3d& a = tr.p_m[hint];
  const Eigen::Vector3d& b = tr.p_m[hint + 1];
  p = a + f * (b - a);
  speed = dt > 0 ? (b - a).norm() / (dt * 1e-9) : 0.0;
  return true;
}

// Mean of aligned_errors() without storing the errors (same samples, same summation order, so
// the same value); +inf when no sample counts. The delay search evaluates it ~130 times.
// `stride` > 1 evaluates every stride-th measured sample only (the coarse delay grid).
double mean_aligned_error(const Trajectory& commanded, const Trajectory& measured, double delay_s,
                          const TrackingOptions& options, std::size_t stride = 1) {
  double sum = 0.0;
  std::size_t count = 0;
  std::size_t hint = 0;
  const double delay_ns = delay_s * 1e9;
  for (std::size_t i = 0; i < measured.size(); i += stride) {
    const int64_t t = measured.t_ns[i];
    if (t < options.t_begin_ns || t > options.t_end_ns) continue;
    Eigen::Vector3d p;
    double speed = 0.0;
    if (!sample_at(commanded, static_cast<double>(t) - delay_ns, p, speed, hint)) continue;
    if (speed <= options.min_speed_m_s) continue;
    sum += (measured.p_m[i] - p).norm();
    ++count;
  }
  return count == 0 ? std::numeric_limits<double>::infinity() : sum / static_cast<double>(count);
}

}  // namespace

std::vector<double> aligned_errors(const Trajectory& commanded, const Trajectory& measured,
                                   double delay_s, const TrackingOptions& options,
                                   std::vector<int64_t>* times) {
  std::vector<double> errors;
  errors.reserve(measured.size());
  std::size_t hint = 0;
  const double delay_ns = delay_s * 1e9;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    const int64_t t = measured.t_ns[i];
    if (t < options.t_begin_ns || t > options.t_end_ns) continue;
    Eigen::Vector3d p;
    double speed = 0.0;
    if (!sample_at(commanded, static_cast<double>(t) - delay_ns, p, speed, hint)) continue;
    if (speed <= options.min_speed_m_s) continue;
    errors.push_back((measured.p_m[i] - p).norm());
    if (times != nullptr) times->push_back(t);
  }
  return errors;
}

TrackingResult analyze_tracking(const Trajectory& commanded, const Trajectory& measured,
                                const TrackingOptions& options) {
  TrackingResult result;
  // Raw errors use the same sample mask as the aligned ones at zero delay.
  result.raw = error_stats(aligned_errors(commanded, measured, 0.0, options));

  // The sample set depends on the delay (speed mask, overlap); to compare delays fairly, the
  // objective is the mean over the samples valid at that delay.
  auto objective = [&](double d) { return mean_aligned_error(commanded, measured, d, options); };
  // The coarse grid on a subsample (the objective is a mean over thousands of samples: every
  // fifth of a 1 kHz stream ranks the grid points the same), then all samples from here on.
  const auto stride = static_cast<std::size_t>(std::max(1, options.coarse_stride));
  double best_d = options.min_delay_s;
  double best_coarse = std::numeric_limits<double>::infinity();
  for (double d = options.min_delay_s; d <= options.max_delay_s + 1e-12;
       d += options.coarse_step_s) {
    const double v = mean_aligned_error(commanded, measured, d, options, stride);
    if (v < best_coarse) {
      best_coarse = v;
      best_d = d;
    }
  }
  const double best_v = stride == 1 ? best_coarse : objective(best_d);
  // Golden-section refinement within ±1 coarse step.
  double lo = std::max(options.min_delay_s, best_d - options.coarse_step_s);
  double hi = std::min(options.max_delay_s, best_d + options.coarse_step_s);
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = hi - g * (hi - lo);
  double x2 = lo + g * (hi - lo);
  double f1 = objective(x1);
  double f2 = objective(x2);
  while (hi - lo > 5e-5) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = objective(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = objective(x2);
    }
  }
  const double refined = 0.5 * (lo + hi);
  result.delay_s = objective(refined) <= best_v ? refined : best_d;
  result.aligned = error_stats(aligned_errors(commanded, measured, result.delay_s, options));
  return result;
}

}  // namespace openmaster::analysis
