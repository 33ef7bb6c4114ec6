#include "leader/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <numbers>

#include "core/config.hpp"

namespace openmaster::leader {

const char* side_name(Side s) { return s == Side::kRight ? "right" : "left"; }

ArmControlConfig left_arm_defaults() {
  ArmControlConfig c;
  c.gravity_scale = {1.00, 1.15, 1.45, 1.80, 2.40, 1.00};
  c.bias_torque_nm = {0.0, -0.20, 0.0, 0.10, -0.20, -0.05};
  c.damping_nm_s_per_rad = {0.0, 0.0, 0.0, 0.07, 0.0, 0.03};
  return c;
}

// 13 postures: the centre, 4 axial and 4 diagonal at 45°, 4 axial at 90°. The currents are a
// representative shape (gravity ∝ sin of the posture, friction larger than gravity everywhere,
// as the paper found); `openmaster calibrate` replaces them with a measured sweep.
std::vector<BreakawayPoint> default_breakaway_table() {
  constexpr double d45 = std::numbers::pi / 4.0;
  constexpr double d90 = std::numbers::pi / 2.0;
  const std::array<std::array<double, 2>, 13> postures{{{0.0, 0.0},
                                                        {d45, 0.0},
                                                        {-d45, 0.0},
                                                        {0.0, d45},
                                                        {0.0, -d45},
                                                        {d45, d45},
                                                        {d45, -d45},
                                                        {-d45, d45},
                                                        {-d45, -d45},
                                                        {d90, 0.0},
                                                        {-d90, 0.0},
                                                        {0.0, d90},
                                                        {0.0, -d90}}};
  std::vector<BreakawayPoint> table;
  table.reserve(postures.size());
  for (const auto& q : postures) {
    const double ig7 = 0.10 * std::sin(q[0]);
    const double ig8 = 0.20 * std::sin(q[1]) * std::cos(q[0]);
    const double if7 = 0.32 + 0.03 * std::cos(q[1]);
    const double if8 = 0.38 + 0.02 * std::cos(q[0]);
    // Rounded to 0.1 mA so the shipped YAML and the defaults agree digit for digit.
    auto r = [](double x) { return std::round(x * 1e4) / 1e4; };
    BreakawayPoint p;
    p.q_rad = {r(q[0]), r(q[1])};
    p.i_plus_a = {r(ig7 + if7), r(ig8 + if8)};
    p.i_minus_a = {r(ig7 - if7), r(ig8 - if8)};
    table.push_back(p);
  }
  return table;
}

LeaderConfig default_leader_config(Side side) {
  LeaderConfig c;
  c.side = side;
  if (side == Side::kLeft) c.arm = left_arm_defaults();
  return c;
}

namespace {
[[noreturn]] void fail(const std::string& source, const std::string& key,
                       const std::string& expected, double got) {
  throw core::ConfigError(source + ": " + key + ": expected " + expected + ", got " +
                          std::to_string(got));
}
void positive(const std::string& source, const std::string& key, double v) {
  if (!(v > 0.0) || !std::isfinite(v)) fail(source, key, "a positive finite number", v);
}
void non_negative(const std::string& source, const std::string& key, double v) {
  if (!(v >= 0.0) || !std::isfinite(v)) fail(source, key, "a non-negative finite number", v);
}
void unit_sign(const std::string& source, const std::string& key, double v) {
  if (v != 1.0 && v != -1.0) fail(source, key, "+1 or -1", v);
}
}  // namespace

void validate(const LeaderConfig& c, const std::string& src) {
  for (int j = 0; j < devices::kArmJoints; ++j) {
    const auto i = static_cast<std::size_t>(j);
    const std::string n = "[" + std::to_string(j) + "]";
    if (!std::isfinite(c.arm.gravity_scale[i])) {
      fail(src, "arm.gravity_scale" + n, "finite", c.arm.gravity_scale[i]);
    }
    if (!std::isfinite(c.arm.bias_torque_nm[i])) {
      fail(src, "arm.bias_torque_nm" + n, "finite", c.arm.bias_torque_nm[i]);
    }
    non_negative(src, "arm.damping_nm_s_per_rad" + n, c.arm.damping_nm_s_per_rad[i]);
    positive(src, "arm.torque_limit_nm" + n, c.arm.torque_limit_nm[i]);
    non_negative(src, "arm.hold_kp_nm_per_rad" + n, c.arm.hold_kp_nm_per_rad[i]);
    non_negative(src, "arm.hold_kd_nm_s_per_rad" + n, c.arm.hold_kd_nm_s_per_rad[i]);
  }
  positive(src, "arm.stale_after_s", c.arm.stale_after_s);
  non_negative(src, "arm.gravity_hold_s", c.arm.gravity_hold_s);
  non_negative(src, "arm.recover_after_s", c.arm.recover_after_s);
  positive(src, "arm.max_velocity_rad_s", c.arm.max_velocity_rad_s);

  const auto& w = c.wrist;
  positive(src, "wrist.kt_nm_per_a", w.kt_nm_per_a);
  positive(src, "wrist.current_ratio", w.current_ratio);
  positive(src, "wrist.current_limit_a", w.current_limit_a);
  positive(src, "wrist.rate_hz", w.rate_hz);
  positive(src, "wrist.stale_after_s", w.stale_after_s);
  non_negative(src, "wrist.gravity_gain", w.gravity_gain);
  non_negative(src, "wrist.friction_gain", w.friction_gain);
  non_negative(src, "wrist.current_on_a", w.current_on_a);
  positive(src, "wrist.idw_power", w.idw_power);
  for (std::size_t a = 0; a < 2; ++a) {
    unit_sign(src, "wrist.axes[" + std::to_string(a) + "].sign", w.axes[a].sign);
  }
  if (w.breakaway.empty()) {
    throw core::ConfigError(src + ": wrist.breakaway: expected at least one posture, got none");
  }
  for (std::size_t k = 0; k < w.breakaway.size(); ++k) {
    const auto& p = w.breakaway[k];
    for (std::size_t a = 0; a < 2; ++a) {
      const std::string n = "wrist.breakaway[" + std::to_string(k) + "]";
      if (!std::isfinite(p.q_rad[a])) fail(src, n + ".q_rad", "finite", p.q_rad[a]);
      if (!(p.i_plus_a[a] >= p.i_minus_a[a])) {
        fail(src, n + ".i_plus_a", ">= i_minus_a (" + std::to_string(p.i_minus_a[a]) + ")",
             p.i_plus_a[a]);
      }
    }
  }
  const auto& g = w.gate;
  positive(src, "wrist.gate.velocity_filter_hz", g.velocity_filter_hz);
  positive(src, "wrist.gate.on_threshold_rad_s", g.on_threshold_rad_s);
  non_negative(src, "wrist.gate.off_threshold_rad_s", g.off_threshold_rad_s);
  if (g.off_threshold_rad_s > g.on_threshold_rad_s) {
    fail(src, "wrist.gate.off_threshold_rad_s", "<= on_threshold_rad_s", g.off_threshold_rad_s);
  }
  non_negative(src, "wrist.gate.hold_off_s", g.hold_off_s);
  positive(src, "wrist.gate.ramp_in_s", g.ramp_in_s);
  positive(src, "wrist.gate.ramp_out_s", g.ramp_out_s);
  const auto& t = w.thermal;
  positive(src, "wrist.thermal.winding_resistance_ohm", t.winding_resistance_ohm);
  positive(src, "wrist.thermal.thermal_resistance_k_per_w", t.thermal_resistance_k_per_w);
  positive(src, "wrist.thermal.thermal_capacitance_j_per_k", t.thermal_capacitance_j_per_k);
  positive(src, "wrist.thermal.duty_window_s", t.duty_window_s);
  non_negative(src, "wrist.thermal.duty_threshold_a", t.duty_threshold_a);
  non_negative(src, "wrist.thermal.hysteresis_c", t.hysteresis_c);
  if (!(t.derate_start_c <= t.cutoff_c)) {
    fail(src, "wrist.thermal.derate_start_c", "<= cutoff_c", t.derate_start_c);
  }
  if (!(t.derate_min_fraction >= 0.0 && t.derate_min_fraction <= 1.0)) {
    fail(src, "wrist.thermal.derate_min_fraction", "in [0, 1]", t.derate_min_fraction);
  }

  unit_sign(src, "grasp.sign", c.grasp.sign);
  if (!(c.grasp.closed_deg > c.grasp.open_deg)) {
    fail(src, "grasp.closed_deg", "> open_deg (" + std::to_string(c.grasp.open_deg) + ")",
         c.grasp.closed_deg);
  }
  positive(src, "grasp.counts_per_rev", c.grasp.counts_per_rev);
  non_negative(src, "grasp.range_margin_deg", c.grasp.range_margin_deg);
  positive(src, "grasp.stale_after_s", c.grasp.stale_after_s);

  non_negative(src, "clutch.debounce_s", c.clutch.debounce_s);
  positive(src, "clutch.stale_after_s", c.clutch.stale_after_s);
  positive(src, "model.mass_scale", c.model.mass_scale);
}

LeaderConfig load_leader_config(const std::string& path,
                                std::vector<std::string>* unsafe_overrides) {
  const std::string text = core::read_config_file(path);
  // Peek at `side` to pick that hand's defaults; the strict pass below re-reads it.
  Side side = Side::kRight;
  try {
    const YAML::Node root = YAML::Load(text);
    if (root.IsMap() && root["side"] && root["side"].IsScalar()) {
      if (root["side"].Scalar() == "left") side = Side::kLeft;
    }
  } catch (const YAML::Exception&) {
    // apply_yaml reports the syntax error with its position.
  }
  LeaderConfig config = default_leader_config(side);
  core::apply_yaml(config, text, path, unsafe_overrides);
  validate(config, path);
  return config;
}

}  // namespace openmaster::leader
