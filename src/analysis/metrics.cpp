#include "analysis/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace openmaster::analysis {

namespace {

constexpr uint8_t kAdapterFault = 3;  // link::AdapterState::kFault

struct Interval {
  std::size_t off = 0;  // index of the first released sample
  std::size_t on = 0;   // index of the first re-engaged sample (size() if never)
};

// Released intervals between engaged ones, debounced: a release or engagement shorter than
// min_interval_s is merged into its neighbours.
std::vector<Interval> released_intervals(const MasterSeries& m, double min_interval_s) {
  std::vector<Interval> out;
  const auto min_ns = static_cast<int64_t>(min_interval_s * 1e9);
  bool seen_engaged = false;
  std::size_t i = 0;
  const std::size_t n = m.size();
  while (i < n) {
    if (m.engaged[i] != 0) {
      seen_engaged = true;
      ++i;
      continue;
    }
    // A run of released samples starting at i.
    std::size_t j = i;
    while (j < n && m.engaged[j] == 0) ++j;
    if (seen_engaged) {
      const int64_t end_t = j < n ? m.t_ns[j] : m.t_ns[n - 1];
      if (end_t - m.t_ns[i] >= min_ns || j == n) {
        if (!out.empty() && out.back().on < n && m.t_ns[i] - m.t_ns[out.back().on] < min_ns) {
          out.back().on = j;  // the engagement in between was a bounce: merge
        } else {
          out.push_back({i, j});
        }
      }
    }
    i = j;
  }
  return out;
}

// Index of the last sample with t <= t_ns (0 if none).
std::size_t index_at(const std::vector<int64_t>& t, int64_t t_ns) {
  const auto it = std::upper_bound(t.begin(), t.end(), t_ns);
  return it == t.begin() ? 0 : static_cast<std::size_t>(it - t.begin() - 1);
}

Eigen::Vector3d position_at(const Trajectory& tr, int64_t t_ns) {
  if (tr.size() == 0) return Eigen::Vector3d::Zero();
  const std::size_t k = index_at(tr.t_ns, t_ns);
  if (k + 1 >= tr.size() || tr.t_ns[k] >= t_ns) return tr.p_m[k];
  const double f =
      static_cast<double>(t_ns - tr.t_ns[k]) / static_cast<double>(tr.t_ns[k + 1] - tr.t_ns[k]);
  return tr.p_m[k] + f * (tr.p_m[k + 1] - tr.p_m[k]);
}

// r[k] = max(v[1..k]) (r[0] = INT64_MIN): the first k >= 1 with v[k] >= x is the first with
// r[k] >= x, found by binary search in the non-decreasing r whatever the order of v.
std::vector<int64_t> running_max_from_second(const std::vector<int64_t>& v) {
  std::vector<int64_t> r(v.size(), INT64_MIN);
  for (std::size_t k = 1; k < v.size(); ++k) r[k] = std::max(r[k - 1], v[k]);
  return r;
}

// The first k >= 1 with v[k] >= x, from running_max_from_second(v); v.size() when none.
std::size_t first_at_or_after(const std::vector<int64_t>& running_max, int64_t x) {
  if (running_max.size() < 2) return running_max.size();
  return static_cast<std::size_t>(std::lower_bound(running_max.begin() + 1, running_max.end(), x) -
                                  running_max.begin());
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  sort_values(v);
  return percentile_sorted(v, 0.5);
}

}  // namespace

std::vector<ReleaseEvent> clutch_releases(const HandData& hand, const ClutchOptions& options) {
  std::vector<ReleaseEvent> events;
  const MasterSeries& m = hand.master;
  if (m.size() < 2) return events;
  const bool follower = hand.has_follower();
  const std::vector<int64_t> source_reached =
      follower ? running_max_from_second(hand.target.source_stamp_ns) : std::vector<int64_t>{};
  for (const Interval& iv : released_intervals(m, options.min_interval_s)) {
    ReleaseEvent e;
    e.t_release_ns = m.t_ns[iv.off];
    if (iv.on >= m.size()) {
      e.t_engage_ns = m.t_ns.back();
      e.excluded = true;
      e.excluded_why = "recording ended while released";
      events.push_back(e);
      continue;
    }
    e.t_engage_ns = m.t_ns[iv.on];
    e.hand_repositioning_m = (m.p_W_m[iv.on] - m.p_W_m[iv.off]).norm();
    for (std::size_t k = iv.off; k < iv.on; ++k) {
      if ((m.flags[k] & 0x1U) == 0) {
        e.excluded = true;
        e.excluded_why = "master state invalid during release";
      }
    }
    if (follower) {
      const FollowerSeries& f = hand.follower;
      const std::size_t k0 = index_at(f.tip_F.t_ns, e.t_release_ns);
      const std::size_t k1 = index_at(f.tip_F.t_ns, e.t_engage_ns);
      const Eigen::Vector3d tip0 = f.tip_F.p_m[k0];
      for (std::size_t k = k0; k <= k1 && k < f.tip_F.size(); ++k) {
        e.instrument_motion_release_m =
            std::max(e.instrument_motion_release_m, (f.tip_F.p_m[k] - tip0).norm());
        if (k < f.adapter_state.size() && f.adapter_state[k] == kAdapterFault) {
          e.excluded = true;
          e.excluded_why = "follower fault during release";
        }
      }
      const int64_t after = e.t_engage_ns + static_cast<int64_t>(options.after_window_s * 1e9);
      e.instrument_motion_after_m =
          (position_at(f.tip_F, after) - position_at(f.tip_F, e.t_engage_ns)).norm();
      // Target discontinuity: the first target computed from an engaged sample vs the one before.
      const TargetSeries& tg = hand.target;
      const std::size_t k = first_at_or_after(source_reached, e.t_engage_ns);
      if (k < tg.t_ns.size()) e.reengage_jump_m = (tg.tip_F.p_m[k] - tg.tip_F.p_m[k - 1]).norm();
    }
    // Pedal → engagement latency: the latest pedal edge within 1 s before the engagement.
    const PedalSeries& p = hand.pedal;
    for (std::size_t k = p.t_ns.size(); k-- > 0;) {
      if (p.t_ns[k] <= e.t_engage_ns && e.t_engage_ns - p.t_ns[k] < 1'000'000'000) {
        e.pedal_latency_s = static_cast<double>(e.t_engage_ns - p.t_ns[k]) * 1e-9;
        break;
      }
    }
    events.push_back(e);
  }
  return events;
}

StreamTiming stream_timing(const std::vector<int64_t>& t_ns, const std::vector<uint32_t>* seq) {
  StreamTiming s;
  s.samples = t_ns.size();
  for (std::size_t i = 1; i < t_ns.size(); ++i) {
    const double gap = static_cast<double>(t_ns[i] - t_ns[i - 1]) * 1e-9;
    s.largest_gap_s = std::max(s.largest_gap_s, gap);
    if (gap > 0.020) ++s.gaps_over_20ms;
  }
  if (seq != nullptr && !seq->empty()) {
    const auto [mn, mx] = std::minmax_element(seq->begin(), seq->end());
    s.expected = static_cast<uint64_t>(*mx) - *mn + 1;
    std::vector<uint8_t> seen(s.expected, 0);
    uint32_t highest = (*seq)[0];
    uint64_t unique = 0;
    for (std::size_t i = 0; i < seq->size(); ++i) {
      const uint32_t v = (*seq)[i];
      uint8_t& flag = seen[v - *mn];
      if (flag != 0) {
        ++s.duplicated;
        continue;
      }
      flag = 1;
      ++unique;
      if (i > 0 && v < highest) ++s.reordered;
      highest = std::max(highest, v);
    }
    s.lost = s.expected - unique;
  }
  return s;
}

std::vector<double> dead_times_s(const HandData& hand) {
  std::vector<double> out;
  const MasterSeries& m = hand.master;
  const TargetSeries& tg = hand.target;
  if (m.size() == 0 || tg.t_ns.empty()) return out;
  const uint32_t first = *std::min_element(m.seq.begin(), m.seq.end());
  const uint32_t last = *std::max_element(m.seq.begin(), m.seq.end());
  std::vector<int64_t> publish(static_cast<std::size_t>(last - first) + 1, INT64_MIN);
  for (std::size_t i = 0; i < m.size(); ++i) {
    publish[m.seq[i] - first] = m.publish_ns.empty() ? m.t_ns[i] : m.publish_ns[i];
  }
  out.reserve(tg.t_ns.size());
  for (std::size_t k = 0; k < tg.t_ns.size(); ++k) {
    const uint32_t s = tg.source_seq[k];
    if (s < first || s > last) continue;
    const int64_t pub = publish[s - first];
    if (pub == INT64_MIN) continue;
    out.push_back(static_cast<double>(tg.t_ns[k] - pub) * 1e-9);
  }
  return out;
}

WristSummary wrist_summary(const WristSeries& w, double flow_threshold_a) {
  WristSummary s;
  if (w.t_ns.empty()) return s;
  std::size_t flowing = 0;
  double loss = 0.0;
  uint8_t previous = 0;
  for (std::size_t i = 0; i < w.t_ns.size(); ++i) {
    if (w.current_a[i].cwiseAbs().maxCoeff() > flow_threshold_a) ++flowing;
    loss += w.copper_loss_w[i].sum();
    s.max_temp_c = std::max(s.max_temp_c, w.temperature_c[i].maxCoeff());
    const uint8_t p = i < w.protection.size() ? w.protection[i] : 0;
    if (p == 2 && previous != 2) ++s.protection_events;
    previous = p;
  }
  s.duty = static_cast<double>(flowing) / static_cast<double>(w.t_ns.size());
  s.copper_loss_w = loss / static_cast<double>(w.t_ns.size());
  return s;
}

std::vector<int64_t> grip_movement_times(const MasterSeries& m, double grip_delta) {
  // Grip movements: Schmitt trigger on g while engaged. A movement is a monotone excursion of at
  // least grip_delta; it is counted when it has travelled grip_delta from the last turning point.
  std::vector<int64_t> times;
  bool tracking = false;
  double extreme = 0.0;  // furthest value in the current direction (or the start value)
  int direction = 0;     // +1 rising, −1 falling, 0 not yet moved
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (m.engaged[i] == 0) {
      tracking = false;
      continue;
    }
    const double g = m.grasp[i];
    if (!tracking) {
      tracking = true;
      extreme = g;
      direction = 0;
      continue;
    }
    if (direction == 0) {
      if (std::abs(g - extreme) >= grip_delta) {
        direction = g > extreme ? +1 : -1;
        extreme = g;
        times.push_back(m.t_ns[i]);
      }
    } else if ((g - extreme) * direction > 0) {
      extreme = g;  // still moving the same way
    } else if (std::abs(g - extreme) >= grip_delta) {
      direction = -direction;
      extreme = g;
      times.push_back(m.t_ns[i]);
    }
  }
  return times;
}

OperatorMetrics operator_metrics(const HandData& hand, const OperatorOptions& options) {
  OperatorMetrics r;
  const MasterSeries& m = hand.master;
  const std::size_t n = m.size();
  if (n < 3) return r;
  r.console_time_s = static_cast<double>(m.t_ns.back() - m.t_ns.front()) * 1e-9;
  for (std::size_t i = 1; i < n; ++i) {
    if (m.engaged[i - 1] != 0)
      r.engaged_time_s += static_cast<double>(m.t_ns[i] - m.t_ns[i - 1]) * 1e-9;
  }
  const auto intervals = released_intervals(m, options.min_interval_s);
  std::vector<double> recentring;
  for (const auto& iv : intervals) {
    ++r.releases;
    if (iv.on < n) recentring.push_back((m.p_W_m[iv.on] - m.p_W_m[iv.off]).norm());
  }
  const double minutes = r.console_time_s / 60.0;
  r.clutch_releases_per_min = minutes > 0 ? static_cast<double>(r.releases) / minutes : 0.0;
  r.hand_recentring_m = median_of(recentring);
  r.manipulating_share = r.console_time_s > 0 ? r.engaged_time_s / r.console_time_s : 0.0;

  const std::size_t grips = grip_movement_times(m, options.grip_delta).size();
  const double engaged_min = r.engaged_time_s / 60.0;
  r.grip_movements_per_engaged_min =
      engaged_min > 0 ? static_cast<double>(grips) / engaged_min : 0.0;

  // Speeds by central differences over ±window.
  const auto half = static_cast<int64_t>(options.speed_window_s * 1e9);
  std::vector<double> angular;
  std::size_t lo = 0, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (lo < i && m.t_ns[i] - m.t_ns[lo] > half) ++lo;
    while (hi + 1 < n && m.t_ns[hi + 1] - m.t_ns[i] <= half) ++hi;
    if (hi <= lo || m.engaged[i] == 0) continue;
    const double dt = static_cast<double>(m.t_ns[hi] - m.t_ns[lo]) * 1e-9;
    if (dt <= 0) continue;
    const double v = (m.p_W_m[hi] - m.p_W_m[lo]).norm() / dt;
    r.hand_speed_m_s.push_back(v);
    r.tip_speed_m_s.push_back(v * options.motion_scale);
    const Eigen::Quaterniond dq = m.q_W[lo].conjugate() * m.q_W[hi];
    const double angle = 2.0 * std::atan2(dq.vec().norm(), std::abs(dq.w()));
    angular.push_back(angle / dt);
  }
  r.handle_angular_speed_rad_s = median_of(angular);
  return r;
}

ReferenceStats reference_stats(std::vector<double> values) {
  ReferenceStats s;
  s.n = values.size();
  if (values.empty()) return s;
  sort_values(values);
  s.median = percentile_sorted(values, 0.5);
  s.q1 = percentile_sorted(values, 0.25);
  s.q3 = percentile_sorted(values, 0.75);
  return s;
}

double normalise(double x, const ReferenceStats& ref) {
  const double iqr = ref.q3 - ref.q1;
  return iqr > 0 ? (x - ref.median) / iqr : 0.0;
}

std::vector<double> quantiles(std::vector<double> values, const std::vector<double>& qs) {
  std::vector<double> out;
  sort_values(values);
  out.reserve(qs.size());
  for (double q : qs) out.push_back(percentile_sorted(values, q));
  return out;
}

}  // namespace openmaster::analysis
