#pragma once
// Wrist identification (paper §III-C): drive-reported / commanded current ratio at stall, the
// torque constant K_t from a known load, and bidirectional break-away sweeps over postures that
// separate gravity and friction current (Eq. 2: i_g = (i⁺ + i⁻)/2, i_f = (i⁺ − i⁻)/2).
// Currents are commanded currents in motor sign, as the wrist controller's table expects.

#include <array>
#include <string>
#include <vector>

#include "calibration/session.hpp"
#include "leader/config.hpp"

namespace openmaster::calibration {

// ---- 1. wrist-current ----------------------------------------------------------------------
struct WristCurrentOptions {
  std::vector<double> levels_a = {0.30, 0.70, 1.10, 1.50};  // commanded, A (each ± direction)
  std::array<bool, 2> axes = {true, true};                  // q7, q8
  double settle_s = 0.15;                                   // after each level change, s
  double measure_s = 0.30;                                  // averaging window, s
  double max_motion_rad = 0.2;  // the axis must stay at stall: more motion aborts, rad
};
struct CurrentLevel {
  int axis = 0;
  double commanded_a = 0.0;
  double reported_a = 0.0;  // mean over the window
  double ratio = 0.0;
};
struct WristCurrentResult {
  std::vector<CurrentLevel> levels;
  double ratio = 0.0;         // least-squares slope reported/commanded through the origin
  double ratio_spread = 0.0;  // standard deviation of the per-level ratios
  double residual_a = 0.0;    // rms residual of the fit, A
  void apply(leader::LeaderConfig& c) const { c.wrist.current_ratio = ratio; }
  [[nodiscard]] std::string summary() const;
  [[nodiscard]] std::string json() const;
};
WristCurrentResult calibrate_wrist_current(Session& s, const WristCurrentOptions& o);

// ---- break-away primitive ------------------------------------------------------------------
struct BreakawayOptions {
  double ramp_a_per_s = 0.25;            // current ramp, A/s
  double detect_rad = 0.0035;            // motion threshold from the start angle (0.2°), rad
  double rest_s = 0.15;                  // braking rest after detection, s
  double position_kp_a_per_rad = 3.0;    // positioning loop, A/rad
  double position_ki_a_per_rad_s = 6.0;  // A/(rad·s)
  double position_kd_a_s_per_rad = 0.2;  // A·s/rad
  double position_speed_rad_s = 1.0;     // the positioning reference moves at most this, rad/s
  double brake_a_s_per_rad = 0.2;        // damping current while resting after detection, A·s/rad
  double position_max_a = 1.2;           // A
  double position_tolerance_rad = 0.03;  // rad
  double position_timeout_s = 3.0;       // s
};
// Ramps axis' current in `direction` (±1) from 0 until motion is detected; returns the current
// at detection, A (motor sign). Aborts if no motion below the current limit.
double breakaway_current(Session& s, int axis, int direction, const BreakawayOptions& o);
// Moves the wrist to joint posture q (configured signs) with a current PI-D loop, then rests
// with zero current. Returns the posture reached.
std::array<double, 2> move_wrist_to(Session& s, const std::array<double, 2>& q,
                                    const BreakawayOptions& o);

// ---- 2. wrist-kt -----------------------------------------------------------------------------
struct WristKtOptions {
  int axis = 1;                // 0 = q7, 1 = q8
  double load_kg = 0.004;      // known load, kg
  double lever_arm_m = 0.050;  // its lever arm about the axis, m
  double gravity_m_s2 = 9.80665;
  int repeats = 2;             // break-away pairs per condition
  double current_ratio = 0.0;  // reported/commanded; 0: from the config
  BreakawayOptions breakaway;
};
struct WristKtResult {
  int axis = 1;
  double load_torque_nm = 0.0;
  double ig_before_a = 0.0, ig_loaded_a = 0.0, ig_after_a = 0.0;  // Eq. 2 gravity, commanded
  double if_unloaded_a = 0.0;                                     // friction, commanded
  double kt_nm_per_a = 0.0;  // per reported (delivered) current
  double kt_sigma_nm_per_a = 0.0;
  double current_ratio = 0.0;
  void apply(leader::LeaderConfig& c) const { c.wrist.kt_nm_per_a = kt_nm_per_a; }
  [[nodiscard]] std::string summary() const;
  [[nodiscard]] std::string json() const;
};
WristKtResult calibrate_wrist_kt(Session& s, const WristKtOptions& o);

// ---- 3. wrist-breakaway ------------------------------------------------------------------
struct WristBreakawayOptions {
  std::vector<std::array<double, 2>> postures;  // (q7, q8), rad; empty: the 13 default postures
  int repeats = 1;
  BreakawayOptions breakaway;
};
struct BreakawayRow {
  leader::BreakawayPoint point;            // written to the config
  std::array<double, 2> i_g_a{}, i_f_a{};  // Eq. 2
};
struct WristBreakawayResult {
  std::vector<BreakawayRow> rows;
  int friction_dominated = 0;  // postures where i_f > |i_g| on both axes
  double max_spread_a = 0.0;   // largest repeat spread of a break-away current (repeats > 1)
  void apply(leader::LeaderConfig& c) const;
  [[nodiscard]] std::string summary() const;
  [[nodiscard]] std::string json() const;
};
std::vector<std::array<double, 2>> default_wrist_postures();
WristBreakawayResult calibrate_wrist_breakaway(Session& s, const WristBreakawayOptions& o);

}  // namespace openmaster::calibration
