#include "analysis/tracking.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <future>
#include <limits>
#include <numeric>
#include <span>

namespace openmaster::analysis {

double percentile_sorted(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double f = pos - static_cast<double>(lo);
  return sorted[lo] + f * (sorted[hi] - sorted[lo]);
}

void sort_values(std::vector<double>& values) {
  const std::size_t n = values.size();
  if (n < 1024) {
    std::sort(values.begin(), values.end());
    return;
  }
  if (std::is_sorted(values.begin(), values.end())) return;  // e.g. a copy sorted before
  // LSD radix sort, 11 bits a pass, of keys whose unsigned order is the values' order: the sign
  // bit set on positives, every bit flipped on negatives. A pass whose digit every key shares
  // (the high bits of values of one magnitude) is skipped.
  constexpr int kBits = 11;
  constexpr std::size_t kBuckets = std::size_t{1} << kBits;
  constexpr uint64_t kSign = uint64_t{1} << 63;
  std::vector<uint64_t> a(n), b(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto u = std::bit_cast<uint64_t>(values[i]);
    a[i] = (u & kSign) != 0 ? ~u : u | kSign;
  }
  std::array<std::size_t, kBuckets> count{};
  for (int shift = 0; shift < 64; shift += kBits) {
    count.fill(0);
    for (uint64_t k : a) ++count[(k >> shift) & (kBuckets - 1)];
    if (count[(a[0] >> shift) & (kBuckets - 1)] == n) continue;
    std::size_t sum = 0;
    for (std::size_t& c : count) {
      const std::size_t here = c;
      c = sum;
      sum += here;
    }
    for (uint64_t k : a) b[count[(k >> shift) & (kBuckets - 1)]++] = k;
    a.swap(b);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const uint64_t k = a[i];
    values[i] = std::bit_cast<double>((k & kSign) != 0 ? k & ~kSign : ~k);
  }
}

ErrorStats error_stats(std::vector<double> values) {
  ErrorStats s;
  if (values.empty()) return s;
  sort_values(values);
  s.count = values.size();
  s.mean = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(values.size());
  s.median = percentile_sorted(values, 0.5);
  s.p95 = percentile_sorted(values, 0.95);
  s.max = values.back();
  return s;
}

namespace {

// A sampled trajectory of points P (Eigen::Vector3d, or double for an angle) as spans.
template <typename P>
struct Track {
  std::span<const int64_t> t;
  std::span<const P> p;
  [[nodiscard]] std::size_t size() const { return t.size(); }
};

// The aligned-error evaluation of a commanded/measured pair for one set of options: which
// measured samples count at a delay and their errors. It gives what the per-sample
// interpolation (position and segment speed of the commanded trajectory at t − delay, linear)
// gave, value for value: the segment speeds are computed once, with the same expression, and a
// segment at or below the speed threshold is skipped before its position is interpolated. On
// time-sorted series the commanded segment of the first query and the measured samples of a
// window are found by binary search instead of a walk from the start (the same indices).
// Distance of two points, as Eigen computes it for a 3-vector; for an angle it is what the
// 3-vector (angle, 0, 0) gave (sqrt of the square: the zero components add exactly nothing).
double distance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm(); }
double distance(double a, double b) { return std::sqrt((a - b) * (a - b)); }

template <typename P>
class Evaluator {
 public:
  Evaluator(Track<P> commanded, Track<P> measured, const TrackingOptions& options)
      : c_(commanded), m_(measured), o_(options) {
    c_sorted_ = std::is_sorted(c_.t.begin(), c_.t.end());
    m_sorted_ = std::is_sorted(m_.t.begin(), m_.t.end());
    if (c_.size() < 2) return;
    moving_.resize(c_.size() - 1);
    for (std::size_t k = 0; k + 1 < c_.size(); ++k) {
      const double dt = static_cast<double>(c_.t[k + 1]) - static_cast<double>(c_.t[k]);
      const double speed = dt > 0 ? distance(c_.p[k + 1], c_.p[k]) / (dt * 1e-9) : 0.0;
      moving_[k] = (speed <= o_.min_speed_m_s) ? 0 : 1;
    }
  }

  // Calls fn(i, error) for every measured sample i (every stride-th) that counts at delay_s,
  // in increasing i.
  template <typename Fn>
  void for_each(double delay_s, std::size_t stride, Fn&& fn) const {
    if (c_.size() < 2) return;
    const double delay_ns = delay_s * 1e9;
    Walk walk;
    for_each_in_window(stride, [&](std::size_t i, int64_t t) {
      double e = 0.0;
      if (error_at(static_cast<double>(t) - delay_ns, i, walk, e)) fn(i, e);
    });
  }

  // Mean aligned error at delay_s over every stride-th measured sample; +inf when none counts.
  [[nodiscard]] double mean(double delay_s, std::size_t stride = 1) const {
    double sum = 0.0;
    std::size_t count = 0;
    for_each(delay_s, stride, [&](std::size_t, double e) {
      sum += e;
      ++count;
    });
    return count == 0 ? std::numeric_limits<double>::infinity() : sum / static_cast<double>(count);
  }

  // mean(delays[k], stride) for every k, in one pass over the measured samples: for each delay
  // the same samples, interpolations and additions in the same order as mean() (so the same
  // values), while the measured series is read once instead of once a delay.
  void means(std::span<const double> delays, std::size_t stride, std::span<double> out) const {
    const std::size_t nd = delays.size();
    for (std::size_t k = 0; k < nd; ++k) out[k] = std::numeric_limits<double>::infinity();
    if (c_.size() < 2 || nd == 0) return;
    struct Lane {
      double delay_ns;
      Walk walk;
      double sum = 0.0;
      std::size_t count = 0;
    };
    std::vector<Lane> lanes(nd);
    for (std::size_t k = 0; k < nd; ++k) lanes[k].delay_ns = delays[k] * 1e9;
    for_each_in_window(stride, [&](std::size_t i, int64_t t) {
      for (Lane& l : lanes) {
        double e = 0.0;
        if (!error_at(static_cast<double>(t) - l.delay_ns, i, l.walk, e)) continue;
        l.sum += e;
        ++l.count;
      }
    });
    for (std::size_t k = 0; k < nd; ++k) {
      if (lanes[k].count > 0) out[k] = lanes[k].sum / static_cast<double>(lanes[k].count);
    }
  }

  [[nodiscard]] std::vector<double> errors(double delay_s, std::vector<int64_t>* times) const {
    std::vector<double> out;
    for_each(delay_s, 1, [&](std::size_t i, double e) {
      out.push_back(e);
      if (times != nullptr) times->push_back(m_.t[i]);
    });
    return out;
  }

 private:
  // Where one delay's walk over the commanded segments stands.
  struct Walk {
    std::size_t hint = 0;
    bool placed = false;
  };

  // Calls fn(i, t) for every stride-th measured sample i within the window, in increasing i.
  template <typename Fn>
  void for_each_in_window(std::size_t stride, Fn&& fn) const {
    std::size_t i = 0;
    if (m_sorted_ && o_.t_begin_ns != INT64_MIN) {
      const auto first = static_cast<std::size_t>(
          std::lower_bound(m_.t.begin(), m_.t.end(), o_.t_begin_ns) - m_.t.begin());
      i = (first + stride - 1) / stride * stride;
    }
    for (; i < m_.size(); i += stride) {
      const int64_t t = m_.t[i];
      if (t < o_.t_begin_ns || t > o_.t_end_ns) {
        if (m_sorted_ && t > o_.t_end_ns) break;
        continue;
      }
      fn(i, t);
    }
  }

  // The error of measured sample i against the commanded trajectory at q (ns), the walk
  // advanced to q's segment; false when q is outside the commanded span or its segment is at or
  // below the speed threshold. Needs c_.size() >= 2.
  bool error_at(double q, std::size_t i, Walk& w, double& e) const {
    const std::size_t n = c_.size();
    if (q < static_cast<double>(c_.t.front()) || q > static_cast<double>(c_.t.back())) {
      return false;
    }
    std::size_t hint = w.hint;
    if (!w.placed && c_sorted_) hint = segment_of(q);
    w.placed = true;
    if (static_cast<double>(c_.t[hint]) > q) hint = 0;
    while (hint + 1 < n - 1 && static_cast<double>(c_.t[hint + 1]) <= q) ++hint;
    if (static_cast<double>(c_.t[hint + 1]) < q) {
      const auto it = std::upper_bound(c_.t.begin(), c_.t.end(), static_cast<int64_t>(q));
      hint = static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - c_.t.begin() - 1));
      hint = std::min(hint, n - 2);
    }
    w.hint = hint;
    if (moving_[hint] == 0) return false;
    const double t0 = static_cast<double>(c_.t[hint]);
    const double dt = static_cast<double>(c_.t[hint + 1]) - t0;
    const double f = dt > 0 ? (q - t0) / dt : 0.0;
    const P& a = c_.p[hint];
    const P& b = c_.p[hint + 1];
    const P p = a + f * (b - a);
    e = distance(m_.p[i], p);
    return true;
  }

  // The segment the walk from the first sample reaches for q (sorted commanded times): the last
  // k <= n − 2 with t[k] <= q.
  [[nodiscard]] std::size_t segment_of(double q) const {
    std::size_t lo = 0, hi = c_.size() - 2;  // t[lo] <= q holds (q >= front)
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo + 1) / 2;
      if (static_cast<double>(c_.t[mid]) <= q) {
        lo = mid;
      } else {
        hi = mid - 1;
      }
    }
    return lo;
  }

  Track<P> c_, m_;
  const TrackingOptions& o_;
  std::vector<uint8_t> moving_;
  bool c_sorted_ = false;
  bool m_sorted_ = false;
};

Track<Eigen::Vector3d> track(const Trajectory& tr) { return {tr.t_ns, tr.p_m}; }

Track<double> track(const AngleSeries& s) {
  const std::size_t n = std::min(s.t_ns.size(), s.rad.size());
  return {s.t_ns.first(n), s.rad.first(n)};
}

// The delay minimising the mean aligned error: a coarse grid on every coarse_stride-th measured
// sample, then golden-section refinement on all samples.
template <typename P>
TrackingResult search_delay(const Evaluator<P>& ev, const TrackingOptions& options) {
  TrackingResult result;
  // Raw errors use the same sample mask as the aligned ones at zero delay.
  result.raw = error_stats(ev.errors(0.0, nullptr));

  // The sample set depends on the delay (speed mask, overlap); to compare delays fairly, the
  // objective is the mean over the samples valid at that delay.
  auto objective = [&](double d) { return ev.mean(d); };
  // The coarse grid on a subsample (the objective is a mean over thousands of samples: every
  // fifth of a 1 kHz stream ranks the grid points the same), then all samples from here on.
  const auto stride = static_cast<std::size_t>(std::max(1, options.coarse_stride));
  std::vector<double> grid;
  for (double d = options.min_delay_s; d <= options.max_delay_s + 1e-12;
       d += options.coarse_step_s) {
    grid.push_back(d);
  }
  // The grid's means, the second half on another thread (each value as computed alone), then
  // the first smallest in grid order.
  std::vector<double> value(grid.size());
  const std::size_t half = grid.size() / 2;
  auto evaluate = [&](std::size_t from, std::size_t to) {
    ev.means(std::span<const double>(grid).subspan(from, to - from), stride,
             std::span<double>(value).subspan(from, to - from));
  };
  auto second = std::async(std::launch::async, evaluate, half, grid.size());
  evaluate(0, half);
  second.get();
  double best_d = options.min_delay_s;
  double best_coarse = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < grid.size(); ++k) {
    if (value[k] < best_coarse) {
      best_coarse = value[k];
      best_d = grid[k];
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
  result.aligned = error_stats(ev.errors(result.delay_s, nullptr));
  return result;
}

}  // namespace

std::vector<double> aligned_errors(const Trajectory& commanded, const Trajectory& measured,
                                   double delay_s, const TrackingOptions& options,
                                   std::vector<int64_t>* times) {
  return Evaluator(track(commanded), track(measured), options).errors(delay_s, times);
}

void for_each_aligned_error(const Trajectory& commanded, const Trajectory& measured, double delay_s,
                            const TrackingOptions& options,
                            const std::function<void(int64_t, double)>& fn) {
  const Track<Eigen::Vector3d> m = track(measured);
  Evaluator(track(commanded), m, options).for_each(delay_s, 1, [&](std::size_t i, double e) {
    fn(m.t[i], e);
  });
}

TrackingResult analyze_tracking(const Trajectory& commanded, const Trajectory& measured,
                                const TrackingOptions& options) {
  return search_delay(Evaluator(track(commanded), track(measured), options), options);
}

TrackingResult analyze_angle_tracking(const AngleSeries& commanded, const AngleSeries& measured,
                                      const TrackingOptions& options) {
  return search_delay(Evaluator(track(commanded), track(measured), options), options);
}

}  // namespace openmaster::analysis
