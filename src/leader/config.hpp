#pragma once
// Configuration of the operator side (one file per hand: config/leader_right.yaml,
// config/leader_left.yaml). Plain structs with the paper's defaults and a visit() that names
// every field (core/config.hpp). Units are in the field names; the shipped YAML files document
// every key with its unit and default.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "devices/leader_arm.hpp"
#include "model/model_config.hpp"

namespace openmaster::leader {

using devices::ArmVector;

enum class Side : uint8_t { kRight = 0, kLeft = 1 };
const char* side_name(Side s);

// Eq. (1): τ_m = S_g·g(q) + τ_b − B·q̇, per joint, plus the stale/invalid-feedback fallback.
struct ArmControlConfig {
  ArmVector gravity_scale{1.00, 1.15, 1.40, 1.78, 2.20, 2.00};     // S_g, 1 (Table III, R)
  ArmVector bias_torque_nm{0.0, -0.10, -0.05, 0.0, -0.20, 0.05};   // τ_b, N·m (Table III, R)
  ArmVector damping_nm_s_per_rad{0.0, 0.0, 0.0, 0.01, 0.0, 0.03};  // B, N·m·s/rad (Table III, R)
  ArmVector torque_limit_nm{8.0, 8.0, 8.0, 6.5, 6.5, 6.5};         // |τ_m| clamp, N·m
  double stale_after_s = 0.025;    // feedback older than this is stale, s
  double gravity_hold_s = 0.050;   // keep the last valid gravity torque this long, s
  double recover_after_s = 0.100;  // valid feedback needed to leave the damped hold, s
  ArmVector hold_kp_nm_per_rad{10.0, 10.0, 10.0, 4.0, 4.0, 2.0};  // damped hold, N·m/rad
  ArmVector hold_kd_nm_s_per_rad{0.8, 0.8, 0.8, 0.3, 0.3, 0.2};   // damped hold, N·m·s/rad
  bool hold_keep_gravity = true;      // damped hold keeps the last valid gravity torque as τ_ff
  bool require_enabled = true;        // feedback without arm_status::kEnabled is invalid
  uint32_t fault_status_mask = 0x3E;  // arm_status bits that invalidate feedback (EStop..OverTemp)
  double max_velocity_rad_s = 10.0;   // |q̇| above this is implausible → invalid, rad/s

  template <class V>
  void visit(V& v) {
    v("gravity_scale", gravity_scale);
    v("bias_torque_nm", bias_torque_nm);
    v("damping_nm_s_per_rad", damping_nm_s_per_rad);
    v("torque_limit_nm", torque_limit_nm);
    v("stale_after_s", stale_after_s);
    v("gravity_hold_s", gravity_hold_s);
    v("recover_after_s", recover_after_s);
    v("hold_kp_nm_per_rad", hold_kp_nm_per_rad);
    v("hold_kd_nm_s_per_rad", hold_kd_nm_s_per_rad);
    v("hold_keep_gravity", hold_keep_gravity);
    v("require_enabled", require_enabled);
    v("fault_status_mask", fault_status_mask);
    v("max_velocity_rad_s", max_velocity_rad_s);
  }
};

// Table III values of the left arm (the struct defaults are the right arm's).
ArmControlConfig left_arm_defaults();

// Per wrist axis: q = sign·(motor angle − zero_offset_rad). Index 0 = q7, 1 = q8.
struct WristAxisConfig {
  double sign = -1.0;            // s7 / s8 (hardware-protocols §2.2 item 5), ±1
  double zero_offset_rad = 0.0;  // motor angle at q = 0, rad
  template <class V>
  void visit(V& v) {
    v("sign", sign);
    v("zero_offset_rad", zero_offset_rad);
  }
};

// One break-away posture (Eq. 2): commanded currents, motor sign, for axis q7 [0] and q8 [1].
struct BreakawayPoint {
  std::array<double, 2> q_rad{};      // posture (q7, q8), rad
  std::array<double, 2> i_plus_a{};   // break-away current in + direction, A
  std::array<double, 2> i_minus_a{};  // break-away current in − direction, A
  template <class V>
  void visit(V& v) {
    v("q_rad", q_rad);
    v("i_plus_a", i_plus_a);
    v("i_minus_a", i_minus_a);
  }
};

struct MotionGateConfig {
  double velocity_filter_hz = 25.0;   // first-order low-pass on the drive velocity, Hz
  double on_threshold_rad_s = 0.35;   // |v| above → operator moving, rad/s
  double off_threshold_rad_s = 0.12;  // |v| below (for hold_off_s) → at rest, rad/s
  double hold_off_s = 0.15;           // time below off threshold before the gate closes, s
  double ramp_in_s = 0.04;            // gate 0 → 1 time, s
  double ramp_out_s = 0.25;           // gate 1 → 0 time, s
  template <class V>
  void visit(V& v) {
    v("velocity_filter_hz", velocity_filter_hz);
    v("on_threshold_rad_s", on_threshold_rad_s);
    v("off_threshold_rad_s", off_threshold_rad_s);
    v("hold_off_s", hold_off_s);
    v("ramp_in_s", ramp_in_s);
    v("ramp_out_s", ramp_out_s);
  }
};

enum class HeatingCurrent : uint8_t { kReported, kCommandedScaled };

// First-order case-temperature model C·dT/dt = I²R − (T − T_amb)/R_th, fitted to the paper's
// two observations (see docs/leader.md): current-on 37 → 52 °C within 2 min, motion-gated ≈36 °C.
struct ThermalConfig {
  double winding_resistance_ohm = 3.4;        // R of I²R, Ω
  double thermal_resistance_k_per_w = 15.0;   // case → ambient, K/W
  double thermal_capacitance_j_per_k = 14.0;  // lumped, J/K (τ = 210 s)
  double ambient_c = 31.0;                    // °C
  double initial_c = 36.0;                    // estimate at start (overridden by the drive), °C
  double derate_start_c = 45.0;               // limit scaled down from here, °C
  double derate_min_fraction = 0.3;           // limit fraction just below cut-off, 1
  double cutoff_c = 48.0;                     // protection threshold: output 0, °C
  double hysteresis_c = 3.0;                  // leave derate/cut-off this far below, °C
  double duty_window_s = 60.0;                // sliding window of duty and mean loss, s
  double duty_threshold_a = 0.02;             // |true current| above → current flowing, A
  bool use_reported_temperature = true;       // protect on max(estimate, drive temperature)
  HeatingCurrent heating_current = HeatingCurrent::kReported;
  template <class V>
  void visit(V& v) {
    v("winding_resistance_ohm", winding_resistance_ohm);
    v("thermal_resistance_k_per_w", thermal_resistance_k_per_w);
    v("thermal_capacitance_j_per_k", thermal_capacitance_j_per_k);
    v("ambient_c", ambient_c);
    v("initial_c", initial_c);
    v("derate_start_c", derate_start_c);
    v("derate_min_fraction", derate_min_fraction);
    v("cutoff_c", cutoff_c);
    v("hysteresis_c", hysteresis_c);
    v("duty_window_s", duty_window_s);
    v("duty_threshold_a", duty_threshold_a);
    v("use_reported_temperature", use_reported_temperature);
    v.choice("heating_current", heating_current,
             {{"reported", HeatingCurrent::kReported},
              {"commanded_scaled", HeatingCurrent::kCommandedScaled}});
  }
};

enum class WristMode : uint8_t { kMotionGated, kCurrentOn, kOff };

std::vector<BreakawayPoint> default_breakaway_table();

struct WristConfig {
  double kt_nm_per_a = 0.0613;   // torque constant, N·m/A
  double current_ratio = 0.631;  // drive-reported / commanded current, 1
  double current_limit_a = 1.5;  // |commanded current| limit per axis, A
  double rate_hz = 200.0;        // loop rate (first-cycle dt), Hz
  double stale_after_s = 0.025;  // feedback older than this is stale, s
  WristMode mode = WristMode::kMotionGated;
  double gravity_gain = 1.0;   // scale of i_g, 1
  double friction_gain = 0.8;  // scale of i_f in the assistance, 1
  double current_on_a = 1.5;   // current_on mode: constant holding current, A
  double idw_power = 2.0;      // inverse-distance weighting exponent, 1
  std::array<WristAxisConfig, 2> axes{};
  std::vector<BreakawayPoint> breakaway = default_breakaway_table();
  MotionGateConfig gate;
  ThermalConfig thermal;
  template <class V>
  void visit(V& v) {
    v("kt_nm_per_a", kt_nm_per_a);
    v("current_ratio", current_ratio);
    v("current_limit_a", current_limit_a);
    v("rate_hz", rate_hz);
    v("stale_after_s", stale_after_s);
    v.choice("mode", mode,
             {{"motion_gated", WristMode::kMotionGated},
              {"current_on", WristMode::kCurrentOn},
              {"off", WristMode::kOff}});
    v("gravity_gain", gravity_gain);
    v("friction_gain", friction_gain);
    v("current_on_a", current_on_a);
    v("idw_power", idw_power);
    v("axes", axes);
    v("breakaway", breakaway);
    v("gate", gate);
    v("thermal", thermal);
  }
};

struct GraspConfig {
  double sign = 1.0;               // applied to the raw angle before calibration, ±1
  double open_deg = 0.0;           // signed cumulative shaft angle at full opening, deg
  double closed_deg = 19.53;       // ... at full closure (19.53° → 0.45 %/count), deg
  double counts_per_rev = 4096.0;  // sensor counts per shaft turn (12 bit), 1
  double range_margin_deg = 10.0;  // beyond [open, closed] by more → out of range, deg
  double stale_after_s = 0.030;    // sample older than this is stale (167 Hz stream), s
  template <class V>
  void visit(V& v) {
    v("sign", sign);
    v("open_deg", open_deg);
    v("closed_deg", closed_deg);
    v("counts_per_rev", counts_per_rev);
    v("range_margin_deg", range_margin_deg);
    v("stale_after_s", stale_after_s);
  }
};

struct ClutchConfig {
  double debounce_s = 0.030;        // raw level must be stable this long, s
  double stale_after_s = 0.5;       // pedal not heard from for longer → stale (released), s
  bool pressed_engages = true;      // true: pedal pressed = engaged (following)
  bool release_after_fault = true;  // after stale: stay released until the pedal is released
  template <class V>
  void visit(V& v) {
    v("debounce_s", debounce_s);
    v("stale_after_s", stale_after_s);
    v("pressed_engages", pressed_engages);
    v("release_after_fault", release_after_fault);
  }
};

// Placement of this hand's arm base B in the console world W (X_WB).
struct PlacementConfig {
  std::array<double, 3> base_xyz_m{};    // translation of B in W, m
  std::array<double, 3> base_rpy_rad{};  // rotation (URDF rpy: Rz·Ry·Rx), rad
  template <class V>
  void visit(V& v) {
    v("base_xyz_m", base_xyz_m);
    v("base_rpy_rad", base_rpy_rad);
  }
};

struct LeaderConfig {
  Side side = Side::kRight;
  model::ArmModelConfig model;  // URDF, tool point, locked joints, module mass scale
  PlacementConfig placement;
  ArmControlConfig arm;
  WristConfig wrist;
  GraspConfig grasp;
  ClutchConfig clutch;
  template <class V>
  void visit(V& v) {
    v.choice("side", side, {{"right", Side::kRight}, {"left", Side::kLeft}});
    v("model", model);
    v("placement", placement);
    v("arm", arm);
    v("wrist", wrist);
    v("grasp", grasp);
    v("clutch", clutch);
  }
};

// Defaults of one hand (Table III of that side).
LeaderConfig default_leader_config(Side side);
// Reads `side` from the file, starts from that side's defaults and applies the file strictly;
// then validates (throws core::ConfigError naming the file and key).
// With `unsafe_overrides`, the file may carry a top-level `unsafe_overrides:` list (its keys are
// appended there; core/envelope.hpp).
LeaderConfig load_leader_config(const std::string& path,
                                std::vector<std::string>* unsafe_overrides = nullptr);
// Range checks shared by the loader and the constructors (throws core::ConfigError).
void validate(const LeaderConfig& config, const std::string& source);

}  // namespace openmaster::leader
