#include "calibration/wrist.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calibration/stats.hpp"

namespace openmaster::calibration {

// ---- 1. wrist-current ----------------------------------------------------------------------

WristCurrentResult calibrate_wrist_current(Session& s, const WristCurrentOptions& o) {
  if (o.levels_a.empty()) throw std::invalid_argument("wrist-current: no current levels");
  for (double l : o.levels_a) {
    if (!(l > 0.0) || l > s.limits().wrist_current_limit_a + 1e-9) {
      throw std::invalid_argument(fmt::format("wrist-current: level {:.3f} A outside (0, {:.2f}] A",
                                              l, s.limits().wrist_current_limit_a));
    }
  }
  if (!(o.measure_s > 0.0) || o.settle_s < 0.0) {
    throw std::invalid_argument("wrist-current: settle_s must be >= 0 and measure_s > 0");
  }
  s.hold_arm_here();
  s.ask({Action::kHoldWrist, -1, 0.0,
         s.rig().hardware ? "Hold the handle firmly so that neither wrist axis can turn, then "
                            "press Enter (currents up to 1.5 A will be applied)"
                          : "hold the wrist axes at stall"});
  WristCurrentResult r;
  for (int axis = 0; axis < 2; ++axis) {
    if (!o.axes[static_cast<std::size_t>(axis)]) continue;
    const double a0 = s.wrist(axis).angle_rad;
    for (double level : o.levels_a) {
      for (int dir : {1, -1}) {
        const double i_cmd = dir * level;
        s.set_wrist_current(axis, i_cmd);
        s.run_for(o.settle_s);
        const auto n = static_cast<int>(std::ceil(o.measure_s / s.rig().period_s));
        double sum = 0.0;
        for (int k = 0; k < n; ++k) {
          s.step();
          sum += s.wrist(axis).current_a;
          if (std::abs(s.wrist(axis).angle_rad - a0) > o.max_motion_rad) {
            s.stop();
            throw Aborted(fmt::format(
                "calibration aborted: wrist q{} moved {:.2f} rad at {:.2f} A — it is not held at "
                "stall (zero current commanded)",
                axis + 7, s.wrist(axis).angle_rad - a0, i_cmd));
          }
        }
        CurrentLevel cl{axis, i_cmd, sum / n, (sum / n) / i_cmd};
        r.levels.push_back(cl);
        s.progress(fmt::format("  q{}: commanded {:+.3f} A → reported {:+.3f} A (ratio {:.3f})",
                               axis + 7, cl.commanded_a, cl.reported_a, cl.ratio));
      }
      s.set_wrist_current(axis, 0.0);
    }
    s.set_wrist_current(axis, 0.0);
    s.run_for(o.settle_s);
  }
  s.ask({Action::kReleaseAll, -1, 0.0,
         s.rig().hardware ? "Let go of the handle, then press Enter" : "release the handle"});
  double sxy = 0, sxx = 0;
  Accumulator ratios;
  for (const auto& l : r.levels) {
    sxy += l.commanded_a * l.reported_a;
    sxx += l.commanded_a * l.commanded_a;
    ratios.add(l.ratio);
  }
  r.ratio = sxy / sxx;
  r.ratio_spread = ratios.stddev();
  double ss = 0;
  for (const auto& l : r.levels) ss += std::pow(l.reported_a - r.ratio * l.commanded_a, 2);
  r.residual_a = std::sqrt(ss / static_cast<double>(r.levels.size()));
  if (!(r.ratio > 0.05 && r.ratio < 2.0)) {
    throw Aborted(fmt::format(
        "wrist-current: implausible reported/commanded ratio {:.3f} (drive not responding, or "
        "reported current with the opposite sign?)",
        r.ratio));
  }
  return r;
}

std::string WristCurrentResult::summary() const {
  std::string s = fmt::format(
      "Drive-reported / commanded current: {:.3f} ± {:.3f} over {} levels (rms residual {:.1f} mA)"
      ".\n",
      ratio, ratio_spread, levels.size(), 1e3 * residual_a);
  s += fmt::format(
      "The wrist controller will scale its commands by this ratio (paper: 0.631 ± 0.022).\n");
  return s;
}

std::string WristCurrentResult::json() const {
  std::string lv;
  for (const auto& l : levels) {
    if (!lv.empty()) lv += ",";
    lv += fmt::format(R"({{"axis":{},"commanded_a":{:.6g},"reported_a":{:.6g},"ratio":{:.6g}}})",
                      l.axis + 7, l.commanded_a, l.reported_a, l.ratio);
  }
  return fmt::format(
      R"({{"step":"wrist-current","ratio":{:.6g},"ratio_spread":{:.6g},"residual_a":{:.6g},"levels":[{}]}})",
      ratio, ratio_spread, residual_a, lv);
}

// ---- break-away primitive ------------------------------------------------------------------

double breakaway_current(Session& s, int axis, int direction, const BreakawayOptions& o) {
  if (!(o.ramp_a_per_s > 0.0) || !(o.detect_rad > 0.0)) {
    throw std::invalid_argument("break-away: ramp and detection threshold must be > 0");
  }
  const double a0 = s.wrist(axis).angle_rad;
  const double dt = s.rig().period_s;
  const double limit = s.limits().wrist_current_limit_a;
  double i = 0.0;
  for (;;) {
    i += direction * o.ramp_a_per_s * dt;
    if (std::abs(i) > limit) {
      s.stop();
      throw Aborted(fmt::format(
          "calibration aborted: no break-away of q{} in the {} direction up to the {:.2f} A limit "
          "(is the axis blocked or held?)",
          axis + 7, direction > 0 ? "+" : "−", limit));
    }
    s.set_wrist_current(axis, i);
    s.step();
    if (std::abs(s.wrist(axis).angle_rad - a0) > o.detect_rad) break;
  }
  // Rest: a damping current brakes the axis (it slips at Coulomb friction once broken away).
  const auto n = static_cast<int>(std::ceil(o.rest_s / dt));
  for (int k = 0; k < n; ++k) {
    s.set_wrist_current(axis, std::clamp(-o.brake_a_s_per_rad * s.wrist(axis).velocity_rad_s,
                                         -0.5 * limit, 0.5 * limit));
    s.step();
  }
  s.set_wrist_current(axis, 0.0);
  s.step();
  return i;
}

std::array<double, 2> move_wrist_to(Session& s, const std::array<double, 2>& q,
                                    const BreakawayOptions& o) {
  const auto& axes = s.config().wrist.axes;
  std::array<double, 2> integ{};
  const double dt = s.rig().period_s;
  std::array<double, 2> ref = s.wrist_q();
  const auto n = static_cast<int>(o.position_timeout_s / dt);
  int settled = 0;
  for (int k = 0; k < n && settled < 10; ++k) {
    const auto qw = s.wrist_q();
    bool ok = true;
    for (std::size_t a = 0; a < 2; ++a) {
      const double step_max = o.position_speed_rad_s * dt;
      ref[a] += std::clamp(q[a] - ref[a], -step_max, step_max);
      const double e = ref[a] - qw[a];
      const double v = axes[a].sign * s.wrist(static_cast<int>(a)).velocity_rad_s;
      integ[a] = std::clamp(integ[a] + e * dt, -o.position_max_a / o.position_ki_a_per_rad_s,
                            o.position_max_a / o.position_ki_a_per_rad_s);
      const double i_joint =
          std::clamp(o.position_kp_a_per_rad * e + o.position_ki_a_per_rad_s * integ[a] -
                         o.position_kd_a_s_per_rad * v,
                     -o.position_max_a, o.position_max_a);
      s.set_wrist_current(static_cast<int>(a), axes[a].sign * i_joint);
      ok = ok && std::abs(q[a] - qw[a]) < o.position_tolerance_rad && std::abs(v) < 0.05;
    }
    settled = ok ? settled + 1 : 0;
    s.step();
  }
  // Rest at zero current: friction holds the posture (it exceeds gravity).
  s.set_wrist_current(0, 0.0);
  s.set_wrist_current(1, 0.0);
  s.run_for(o.rest_s);
  return s.wrist_q();
}

namespace {

struct Pair {
  double plus = 0, minus = 0;
  [[nodiscard]] double ig() const { return 0.5 * (plus + minus); }
  [[nodiscard]] double i_f() const { return 0.5 * (plus - minus); }
};

Pair breakaway_pair(Session& s, int axis, const BreakawayOptions& o) {
  Pair p;
  p.plus = breakaway_current(s, axis, +1, o);
  p.minus = breakaway_current(s, axis, -1, o);
  return p;
}

void check_breakaway_options(const BreakawayOptions& o) {
  if (!(o.ramp_a_per_s > 0.0 && o.ramp_a_per_s <= 5.0)) {
    throw std::invalid_argument(
        fmt::format("break-away ramp {:.3f} A/s outside (0, 5] A/s", o.ramp_a_per_s));
  }
  if (!(o.position_max_a > 0.0 && o.position_max_a <= 1.5)) {
    throw std::invalid_argument("break-away positioning current outside (0, 1.5] A");
  }
}

}  // namespace

// ---- 2. wrist-kt -----------------------------------------------------------------------------

WristKtResult calibrate_wrist_kt(Session& s, const WristKtOptions& o) {
  if (o.axis < 0 || o.axis > 1) throw std::invalid_argument("wrist-kt: axis must be 0 or 1");
  if (!(o.load_kg > 0.0 && o.load_kg < 0.1) || !(o.lever_arm_m > 0.0 && o.lever_arm_m < 0.3)) {
    throw std::invalid_argument(
        fmt::format("wrist-kt: load {} kg / lever arm {} m outside (0, 0.1) kg / (0, 0.3) m",
                    o.load_kg, o.lever_arm_m));
  }
  if (o.repeats < 1) throw std::invalid_argument("wrist-kt: repeats must be >= 1");
  check_breakaway_options(o.breakaway);
  WristKtResult r;
  r.axis = o.axis;
  r.current_ratio = o.current_ratio > 0.0 ? o.current_ratio : s.config().wrist.current_ratio;
  r.load_torque_nm = o.load_kg * o.gravity_m_s2 * o.lever_arm_m;
  s.hold_arm_here();
  s.ask({Action::kReleaseAll, -1, 0.0,
         s.rig().hardware ? "Let go of the handle (the wrist must turn freely), then press Enter"
                          : "release the handle"});
  const std::array<double, 2> ref = s.wrist_q();
  auto condition = [&](const char* name, Accumulator& ig, Accumulator& i_f) {
    for (int k = 0; k < o.repeats; ++k) {
      (void)move_wrist_to(s, ref, o.breakaway);
      const Pair p = breakaway_pair(s, o.axis, o.breakaway);
      ig.add(p.ig());
      i_f.add(p.i_f());
      s.progress(fmt::format("  {} #{}: i+ {:+.4f} A, i- {:+.4f} A → i_g {:+.4f} A, i_f {:.4f} A",
                             name, k + 1, p.plus, p.minus, p.ig(), p.i_f()));
    }
  };
  Accumulator ig_b, if_b, ig_l, if_l, ig_a, if_a;
  condition("unloaded (before)", ig_b, if_b);
  s.ask({Action::kAttachLoad, o.axis, r.load_torque_nm,
         fmt::format("Hang the {:.1f} g load at {:.0f} mm from the q{} axis (lever horizontal), "
                     "then press Enter",
                     1e3 * o.load_kg, 1e3 * o.lever_arm_m, o.axis + 7)});
  condition("loaded", ig_l, if_l);
  s.ask({Action::kRemoveLoad, o.axis, 0.0, "Remove the load, then press Enter"});
  condition("unloaded (after)", ig_a, if_a);
  r.ig_before_a = ig_b.mean();
  r.ig_loaded_a = ig_l.mean();
  r.ig_after_a = ig_a.mean();
  r.if_unloaded_a = 0.5 * (if_b.mean() + if_a.mean());
  const double d = r.ig_loaded_a - 0.5 * (r.ig_before_a + r.ig_after_a);
  const double res = o.breakaway.ramp_a_per_s * s.rig().period_s;  // detection resolution
  if (std::abs(d) < 5.0 * res) {
    throw Aborted(fmt::format(
        "wrist-kt: the load shifted the gravity current by only {:.4f} A (resolution {:.4f} A): "
        "use a larger load or lever arm, or check that it acts on q{}",
        d, res, o.axis + 7));
  }
  r.kt_nm_per_a = r.load_torque_nm / (r.current_ratio * std::abs(d));
  // Uncertainty of the shift: repeat spread (or the detection resolution if larger).
  auto var = [&](const Accumulator& a) {
    const double sd = std::max(a.stddev(), res / std::sqrt(12.0));
    return sd * sd / static_cast<double>(a.count());
  };
  const double sd_d = std::sqrt(var(ig_l) + 0.25 * (var(ig_b) + var(ig_a)));
  r.kt_sigma_nm_per_a = r.kt_nm_per_a * sd_d / std::abs(d);
  return r;
}

std::string WristKtResult::summary() const {
  return fmt::format(
      "q{}: the {:.2f} mN·m load shifted the break-away gravity current from {:+.4f} A "
      "(before) / {:+.4f} A (after) to {:+.4f} A.\n"
      "K_t = {:.4f} ± {:.4f} N·m/A per drive-reported ampere (ratio {:.3f}; paper 0.0613, "
      "manufacturer 0.05–0.07). Friction current {:.3f} A.\n",
      axis + 7, 1e3 * load_torque_nm, ig_before_a, ig_after_a, ig_loaded_a, kt_nm_per_a,
      kt_sigma_nm_per_a, current_ratio, if_unloaded_a);
}

std::string WristKtResult::json() const {
  return fmt::format(
      R"({{"step":"wrist-kt","axis":{},"load_torque_nm":{:.6g},"ig_before_a":{:.6g},"ig_loaded_a":{:.6g},"ig_after_a":{:.6g},"if_a":{:.6g},"kt_nm_per_a":{:.6g},"kt_sigma_nm_per_a":{:.6g},"current_ratio":{:.6g}}})",
      axis + 7, load_torque_nm, ig_before_a, ig_loaded_a, ig_after_a, if_unloaded_a, kt_nm_per_a,
      kt_sigma_nm_per_a, current_ratio);
}

// ---- 3. wrist-breakaway ------------------------------------------------------------------

std::vector<std::array<double, 2>> default_wrist_postures() {
  std::vector<std::array<double, 2>> p;
  for (const auto& b : leader::default_breakaway_table()) p.push_back(b.q_rad);
  return p;
}

WristBreakawayResult calibrate_wrist_breakaway(Session& s, const WristBreakawayOptions& o) {
  check_breakaway_options(o.breakaway);
  if (o.repeats < 1) throw std::invalid_argument("wrist-breakaway: repeats must be >= 1");
  const auto postures = o.postures.empty() ? default_wrist_postures() : o.postures;
  for (const auto& q : postures) {
    for (double v : q) {
      // 1e-4 rad of slack: tables write π/2 as 1.5708 (the shipped one does).
      if (!(std::abs(v) <= std::numbers::pi / 2.0 + 1e-4)) {
        throw std::invalid_argument(
            fmt::format("wrist-breakaway: posture {:.5f} rad outside ±π/2", v));
      }
    }
  }
  s.hold_arm_here();
  s.ask({Action::kReleaseAll, -1, 0.0,
         s.rig().hardware ? "Let go of the handle (the wrist will be moved and ramped), then "
                            "press Enter"
                          : "release the handle"});
  WristBreakawayResult r;
  int n = 0;
  for (const auto& target : postures) {
    ++n;
    BreakawayRow row;
    std::array<Accumulator, 2> plus, minus;
    std::array<double, 2> reached{};
    for (int rep = 0; rep < o.repeats; ++rep) {
      reached = move_wrist_to(s, target, o.breakaway);
      for (int axis = 0; axis < 2; ++axis) {
        const Pair p = breakaway_pair(s, axis, o.breakaway);
        plus[static_cast<std::size_t>(axis)].add(p.plus);
        minus[static_cast<std::size_t>(axis)].add(p.minus);
      }
    }
    row.point.q_rad = reached;
    for (std::size_t a = 0; a < 2; ++a) {
      row.point.i_plus_a[a] = plus[a].mean();
      row.point.i_minus_a[a] = minus[a].mean();
      row.i_g_a[a] = 0.5 * (plus[a].mean() + minus[a].mean());
      row.i_f_a[a] = 0.5 * (plus[a].mean() - minus[a].mean());
      if (o.repeats > 1) {
        r.max_spread_a = std::max({r.max_spread_a, plus[a].stddev(), minus[a].stddev()});
      }
    }
    if (row.i_f_a[0] > std::abs(row.i_g_a[0]) && row.i_f_a[1] > std::abs(row.i_g_a[1])) {
      ++r.friction_dominated;
    }
    s.progress(fmt::format(
        "  posture {}/{} (q7 {:+.2f}, q8 {:+.2f} rad): q7 i_g {:+.3f} i_f {:.3f} A | q8 i_g "
        "{:+.3f} i_f {:.3f} A",
        n, postures.size(), reached[0], reached[1], row.i_g_a[0], row.i_f_a[0], row.i_g_a[1],
        row.i_f_a[1]));
    r.rows.push_back(row);
  }
  return r;
}

void WristBreakawayResult::apply(leader::LeaderConfig& c) const {
  c.wrist.breakaway.clear();
  for (const auto& row : rows) c.wrist.breakaway.push_back(row.point);
}

std::string WristBreakawayResult::summary() const {
  double ig_max = 0, if_min = 1e9, if_max = 0;
  for (const auto& r : rows) {
    for (std::size_t a = 0; a < 2; ++a) {
      ig_max = std::max(ig_max, std::abs(r.i_g_a[a]));
      if_min = std::min(if_min, r.i_f_a[a]);
      if_max = std::max(if_max, r.i_f_a[a]);
    }
  }
  std::string s = fmt::format(
      "{} postures: gravity current up to {:.3f} A, friction current {:.3f}–{:.3f} A; friction "
      "exceeds gravity at {}/{} postures (paper: all 13).\n",
      rows.size(), ig_max, if_min, if_max, friction_dominated, rows.size());
  if (max_spread_a > 0) s += fmt::format("Largest repeat spread {:.1f} mA.\n", 1e3 * max_spread_a);
  s += "The wrist controller interpolates this table (inverse-distance weighting).\n";
  return s;
}

std::string WristBreakawayResult::json() const {
  std::string rs;
  for (const auto& r : rows) {
    if (!rs.empty()) rs += ",";
    rs += fmt::format(
        R"({{"q_rad":[{:.6g},{:.6g}],"i_plus_a":[{:.6g},{:.6g}],"i_minus_a":[{:.6g},{:.6g}],"i_g_a":[{:.6g},{:.6g}],"i_f_a":[{:.6g},{:.6g}]}})",
        r.point.q_rad[0], r.point.q_rad[1], r.point.i_plus_a[0], r.point.i_plus_a[1],
        r.point.i_minus_a[0], r.point.i_minus_a[1], r.i_g_a[0], r.i_g_a[1], r.i_f_a[0], r.i_f_a[1]);
  }
  return fmt::format(
      R"({{"step":"wrist-breakaway","friction_dominated":{},"max_spread_a":{:.6g},"rows":[{}]}})",
      friction_dominated, max_spread_a, rs);
}

}  // namespace openmaster::calibration
