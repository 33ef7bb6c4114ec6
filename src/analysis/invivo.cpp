#include "analysis/invivo.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::analysis {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// Largest gap between samples of `t` inside [a, b] (including the edges), s.
double largest_gap_s(const std::vector<int64_t>& t, int64_t a, int64_t b) {
  auto it = std::lower_bound(t.begin(), t.end(), a);
  int64_t last = a;
  int64_t gap = 0;
  for (; it != t.end() && *it <= b; ++it) {
    gap = std::max(gap, *it - last);
    last = *it;
  }
  gap = std::max(gap, b - last);
  return static_cast<double>(gap) * 1e-9;
}

// Position of a trajectory at t (linear between samples; the ends held).
Eigen::Vector3d at_time(const Trajectory& tr, int64_t t) {
  const auto it = std::lower_bound(tr.t_ns.begin(), tr.t_ns.end(), t);
  if (it == tr.t_ns.begin()) return tr.p_m.front();
  if (it == tr.t_ns.end()) return tr.p_m.back();
  const auto i = static_cast<std::size_t>(it - tr.t_ns.begin());
  const double f =
      static_cast<double>(t - tr.t_ns[i - 1]) / static_cast<double>(tr.t_ns[i] - tr.t_ns[i - 1]);
  return tr.p_m[i - 1] + f * (tr.p_m[i] - tr.p_m[i - 1]);
}

}  // namespace

std::vector<StallInterval> detect_stalls(const HandData& hand, const StallOptions& o) {
  std::vector<StallInterval> out;
  const Trajectory& f = hand.follower.tip_F;
  const Trajectory& target = hand.target.tip_F;
  if (f.size() < 2 || target.size() < 2 || hand.master.size() < 2) return out;
  const auto min_ns = static_cast<int64_t>(o.min_duration_s * 1e9);
  std::size_t i = 0;
  while (i < f.size()) {
    std::size_t j = i + 1;
    while (j < f.size() && (f.p_m[j] - f.p_m[i]).norm() <= o.frozen_m) ++j;
    const int64_t a = f.t_ns[i], b = f.t_ns[j - 1];
    if (b - a >= min_ns && largest_gap_s(hand.master.t_ns, a, b) <= o.max_stream_gap_s &&
        largest_gap_s(target.t_ns, a, b) <= o.max_stream_gap_s) {
      // The target moved meanwhile, engaged (the operator was driving it), for at least the
      // minimum duration: a stall, not a still hand or a follower holding through a release
      // (whose target starts again only at re-engagement, the follower one lag later).
      const Eigen::Vector3d start = at_time(target, a);
      double moved = 0.0;
      int64_t engaged_ns = 0;
      for (auto it = std::lower_bound(target.t_ns.begin(), target.t_ns.end(), a);
           it != target.t_ns.end() && *it <= b; ++it) {
        const auto k = static_cast<std::size_t>(it - target.t_ns.begin());
        if (k < hand.target.hold.size() && hand.target.hold[k] != 0) continue;
        if (k + 1 < target.size()) engaged_ns += std::min(target.t_ns[k + 1], b) - *it;
        moved = std::max(moved, (target.p_m[k] - start).norm());
      }
      if (engaged_ns < min_ns) moved = 0.0;
      if (moved >= o.min_target_motion_m) out.push_back({a, b, moved});
    }
    i = j;
  }
  return out;
}

Trajectory without_intervals(const Trajectory& t, const std::vector<StallInterval>& stalls) {
  Trajectory out;
  out.reserve(t.size());
  std::size_t s = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    while (s < stalls.size() && stalls[s].t_end_ns < t.t_ns[i]) ++s;
    if (s < stalls.size() && t.t_ns[i] >= stalls[s].t_begin_ns && t.t_ns[i] <= stalls[s].t_end_ns) {
      continue;
    }
    out.push(t.t_ns[i], t.p_m[i]);
  }
  return out;
}

InVivo in_vivo(const HandData& hand, const std::vector<ReleaseEvent>& releases,
               const TrackingResult& tracking, const std::vector<StallInterval>& stalls,
               const OperatorOptions& operator_options, const TrackingOptions& tracking_options) {
  InVivo v;
  v.stalls = stalls;
  const MasterSeries& m = hand.master;
  const Trajectory& tip = hand.follower.tip_F;

  // Re-anchoring and the representative release.
  std::vector<std::size_t> valid;
  for (std::size_t r = 0; r < releases.size(); ++r) {
    if (releases[r].excluded) continue;
    valid.push_back(r);
    if (releases[r].instrument_motion_release_m < 0.001) ++v.reanchored_under_1mm;
  }
  v.valid_releases = valid.size();
  if (!valid.empty() && m.size() > 1) {
    std::vector<std::size_t> by = valid;
    std::sort(by.begin(), by.end(), [&](std::size_t a, std::size_t b) {
      return releases[a].hand_repositioning_m < releases[b].hand_repositioning_m;
    });
    const ReleaseEvent& e = releases[by[by.size() / 2]];
    v.representative.release = static_cast<int>(by[by.size() / 2]);
    v.representative.engage_s = static_cast<double>(e.t_engage_ns - e.t_release_ns) * 1e-9;
    const int64_t a = e.t_release_ns - 500'000'000, b = e.t_engage_ns + 500'000'000;
    const auto r0 = std::lower_bound(m.t_ns.begin(), m.t_ns.end(), e.t_release_ns);
    const std::size_t ir =
        std::min<std::size_t>(static_cast<std::size_t>(r0 - m.t_ns.begin()), m.size() - 1);
    const Eigen::Vector3d tip0 =
        tip.size() > 1 ? at_time(tip, e.t_release_ns) : Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < m.size(); ++i) {
      if (m.t_ns[i] < a || m.t_ns[i] > b) continue;
      v.representative.t_s.push_back(static_cast<double>(m.t_ns[i] - e.t_release_ns) * 1e-9);
      v.representative.hand_mm.push_back((m.p_W_m[i] - m.p_W_m[ir]).norm() * 1e3);
      v.representative.tip_mm.push_back(
          tip.size() > 1 ? (at_time(tip, m.t_ns[i]) - tip0).norm() * 1e3 : 0.0);
    }
  }

  // Residual against the commanded tip speed (stalls left out): the aligned error of each
  // measured sample, binned by the target's speed at t − delay (central difference ±25 ms).
  // The commanded tip: the engaged targets (as the tracking figures take them).
  Trajectory cmd;
  for (std::size_t i = 0; i < hand.target.t_ns.size(); ++i) {
    if (i >= hand.target.hold.size() || hand.target.hold[i] == 0) {
      cmd.push(hand.target.t_ns[i], hand.target.tip_F.p_m[i]);
    }
  }
  if (cmd.size() > 2 && tip.size() > 2) {
    static constexpr double kEdges[] = {0, 5, 10, 20, 40, 80, 160, 1e9};
    std::vector<std::vector<double>> bins(std::size(kEdges) - 1);
    const Trajectory measured = stalls.empty() ? Trajectory{} : without_intervals(tip, stalls);
    const Trajectory& meas = stalls.empty() ? tip : measured;
    const auto delay_ns = static_cast<int64_t>(std::llround(tracking.delay_s * 1e9));
    for_each_aligned_error(
        cmd, meas, tracking.delay_s, tracking_options, [&](int64_t t, double err) {
          const int64_t tc = t - delay_ns;
          const double speed =
              (at_time(cmd, tc + 25'000'000) - at_time(cmd, tc - 25'000'000)).norm() / 0.05 * 1e3;
          for (std::size_t k = 0; k + 1 < std::size(kEdges); ++k) {
            if (speed >= kEdges[k] && speed < kEdges[k + 1]) {
              bins[k].push_back(err);
              break;
            }
          }
        });
    for (std::size_t k = 0; k < bins.size(); ++k) {
      if (bins[k].empty()) continue;
      v.residual_by_speed.push_back({kEdges[k], kEdges[k + 1], error_stats(std::move(bins[k]))});
    }
  }

  // Roll use per engagement (the commanded roll, from the target stream).
  if (m.size() > 1 && hand.target.roll_rad.size() > 1) {
    const auto& tt = hand.target.t_ns;
    const auto& roll = hand.target.roll_rad;
    std::size_t i = 0;
    while (i < m.size()) {
      if (m.engaged[i] == 0) {
        ++i;
        continue;
      }
      std::size_t j = i;
      while (j < m.size() && m.engaged[j] != 0) ++j;
      const int64_t a = m.t_ns[i], b = m.t_ns[j - 1];
      RollEngagement e;
      e.t_begin_s = static_cast<double>(a - m.t_ns.front()) * 1e-9;
      e.duration_s = static_cast<double>(b - a) * 1e-9;
      double lo = INFINITY, hi = -INFINITY, active = 0.0;
      const auto k0 =
          static_cast<std::size_t>(std::lower_bound(tt.begin(), tt.end(), a) - tt.begin());
      for (std::size_t k = k0; k < tt.size() && k < roll.size() && tt[k] <= b; ++k) {
        lo = std::min(lo, roll[k]);
        hi = std::max(hi, roll[k]);
        if (k > k0) {
          const double dt = static_cast<double>(tt[k] - tt[k - 1]) * 1e-9;
          if (dt > 0 && std::abs(roll[k] - roll[k - 1]) / dt > 5.0 / kRadToDeg) active += dt;
        }
      }
      if (hi >= lo && e.duration_s > 0) {
        e.range_deg = (hi - lo) * kRadToDeg;
        e.active_share = active / e.duration_s;
        v.roll.push_back(e);
      }
      i = j;
    }
  }

  // Grasp stability: 1-s windows wholly engaged; stable when no grip movement was counted.
  if (m.size() > 2) {
    const std::vector<int64_t> grips = grip_movement_times(m, operator_options.grip_delta);
    std::size_t i = 0, g = 0;
    for (int64_t start = m.t_ns.front(); start + 1'000'000'000 <= m.t_ns.back();
         start += 1'000'000'000) {
      const int64_t end = start + 1'000'000'000;
      while (i < m.size() && m.t_ns[i] < start) ++i;
      bool engaged = i < m.size();
      std::size_t k = i;
      for (; k < m.size() && m.t_ns[k] < end; ++k) engaged = engaged && m.engaged[k] != 0;
      if (!engaged || k == i) continue;
      while (g < grips.size() && grips[g] < start) ++g;
      ++v.grasp_windows;
      if (g >= grips.size() || grips[g] >= end) ++v.grasp_stable_windows;
    }
  }
  return v;
}

}  // namespace openmaster::analysis
