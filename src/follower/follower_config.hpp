#pragma once
// Patient-side configuration (config/follower.yaml): endpoint adapter, RCM controller, the
// instrument and one ArmConfig per FR3. Frames (DESIGN.md §3): F follower (FR3) base, P trocar
// port (z into the patient), E FR3 flange, S instrument shaft (z along the shaft), I tip, W console
// world, T tool (handle point). Units SI. Defaults are the paper's values where it gives one.

#include <array>
#include <numbers>

#include "core/config.hpp"

namespace openmaster::follower {

// How the master's wrist angles (MasterState.wrist_rad: q7, q8 with the console's signs) drive
// the 2-DoF distal wrist of an articulated instrument (the practice scene's; an endpoint without
// one ignores it): pitch = pitch_sign·q[pitch_from] + pitch_offset_rad, yaw likewise from the
// other angle, each clamped to ±max and rate limited. Absolute, like the jaw: the instrument's
// wrist takes the console wrist's posture (at the rate limit after an engagement).
struct InstrumentWristMap {
  int pitch_from = 0;  // 0: pitch from q7 and yaw from q8; 1: the other way round
  double pitch_sign = 1.0;
  double yaw_sign = 1.0;
  double pitch_offset_rad = 0.0;
  double yaw_offset_rad = 0.0;
  double pitch_max_rad = 1.2;  // |pitch| command limit, rad
  double yaw_max_rad = 1.2;    // |yaw| command limit, rad
  double rate_rad_s = 3.0;     // command rate limit, rad/s
  template <class V>
  void visit(V& v) {
    v("pitch_from", pitch_from);
    v("pitch_sign", pitch_sign);
    v("yaw_sign", yaw_sign);
    v("pitch_offset_rad", pitch_offset_rad);
    v("yaw_offset_rad", yaw_offset_rad);
    v("pitch_max_rad", pitch_max_rad);
    v("yaw_max_rad", yaw_max_rad);
    v("rate_rad_s", rate_rad_s);
  }
};

// Endpoint adapter (Eq. 4, validity checks, jaw). Shared by both hands.
struct AdapterConfig {
  double scale = 1.0 / 3.0;  // motion scale s (paper: 1/3), follower m per console m
  double scale_min = 0.05;   // set_scale() accepts [scale_min, scale_max]
  double scale_max = 1.0;    // −
  std::array<double, 3> tool_axis_T{0.0, 0.0, 1.0};  // handle axis whose twist becomes roll (T)
  double roll_sign = 1.0;  // +1/−1: sign of instrument roll per handle twist
  // Stale window: no valid sample for this long → hold (kStale), s. 18 ms, so that with the 1 ms
  // follower tick and up to one tick from arrival to use the hold is in place within 20 ms of the
  // last sample (3.6 sample periods at 200 Hz).
  double stale_timeout_s = 0.018;
  // More consecutive lost seq numbers → hold (kSequenceGap). 2 lost = a 15 ms gap, inside the
  // stale window; 3 lost (20 ms) already trips it.
  int max_lost_samples = 2;
  double max_jump_m = 0.02;            // max console tool-point motion per sample period, m (W)
  double jaw_rate_per_s = 12.0;        // jaw command rate limit while caught up, 1/s (0…1 per s)
  double jaw_rate_engage_per_s = 0.6;  // slower limit right after engagement, 1/s
  double jaw_catch_up = 0.033;         // |ghost − grasp| below this ends the slow phase, −
  InstrumentWristMap instrument_wrist;
  template <class V>
  void visit(V& v) {
    v("scale", scale);
    v("scale_min", scale_min);
    v("scale_max", scale_max);
    v("tool_axis_T", tool_axis_T);
    v("roll_sign", roll_sign);
    v("stale_timeout_s", stale_timeout_s);
    v("max_lost_samples", max_lost_samples);
    v("max_jump_m", max_jump_m);
    v("jaw_rate_per_s", jaw_rate_per_s);
    v("jaw_rate_engage_per_s", jaw_rate_engage_per_s);
    v("jaw_catch_up", jaw_catch_up);
    v("instrument_wrist", instrument_wrist);
  }
};

// Target response of the RCM controller and its differential-IK gains (follower.md §3.2, §3.4).
enum class Response {
  kLag,   // first-order lag with tau_s on the tip/roll target (default: the paper's platform)
  kFast,  // no target filter; only the IK's own ~1/K lag remains
};

struct RcmConfig {
  Response response = Response::kLag;
  double tau_s = 0.204;  // target lag time constant for kLag, s (--follower-tau)
  // Pure delay on the target for kLag, s: with it the chain target → tip behaves like
  // e^(−s·Td)/(tau·s + 1) (follower.md §3.4). Together with the IK's ~1/K (and a stiff servo's
  // ~10 ms) it reproduces the paper's tip ≈ 230 ms behind the target. Max 0.5 s.
  double dead_time_s = 0.015;
  double dt_s = 0.001;             // controller period, s (1 kHz)
  double clik_gain_per_s = 100.0;  // K: pose-error feedback gain, 1/s (K·dt < 1)
  double dls_lambda = 0.02;        // damping of the least-squares inverse, m (or rad)
  double nullspace_gain = 1.0;     // k0 of joint centring dq0 = k0 (q_mid − q)/range², rad²/s
  double velocity_fraction = 0.9;  // |dq| kept below this fraction of the FR3 envelope, −
  double position_margin_rad = 0.02;  // commanded joints stay this far inside the limits, rad
  double roll_min_rad = -2.6;         // instrument roll range the controller accepts, rad
  double roll_max_rad = 2.6;          // −
  [[nodiscard]] double effective_tau_s() const { return response == Response::kLag ? tau_s : 0.0; }
  [[nodiscard]] double effective_dead_time_s() const {
    return response == Response::kLag ? dead_time_s : 0.0;
  }
  template <class V>
  void visit(V& v) {
    v.choice("response", response, {{"lag", Response::kLag}, {"fast", Response::kFast}});
    v("tau_s", tau_s);
    v("dead_time_s", dead_time_s);
    v("dt_s", dt_s);
    v("clik_gain_per_s", clik_gain_per_s);
    v("dls_lambda", dls_lambda);
    v("nullspace_gain", nullspace_gain);
    v("velocity_fraction", velocity_fraction);
    v("position_margin_rad", position_margin_rad);
    v("roll_min_rad", roll_min_rad);
    v("roll_max_rad", roll_max_rad);
  }
};

// Straight rigid instrument mounted coaxially with the flange z axis.
struct InstrumentConfig {
  double shaft_length_m = 0.40;  // flange face to tip along flange z, m
  // Rotation of the shaft frame S about flange z: R_ES = RotZ(mount_roll_rad). The default makes
  // roll 0 at the home pose with the default port (shaft x = port x).
  double mount_roll_rad = -std::numbers::pi / 4.0;
  template <class V>
  void visit(V& v) {
    v("shaft_length_m", shaft_length_m);
    v("mount_roll_rad", mount_roll_rad);
  }
};

// One FR3 with its trocar, in that arm's base frame F.
struct ArmConfig {
  // Trocar point p_FP, m. Default: 0.25 m below the flange at the home pose (0.15 m inserted).
  std::array<double, 3> trocar_F_m{0.5545, 0.0, 0.3745};
  std::array<double, 4> port_F_xyzw{1.0, 0.0, 0.0, 0.0};  // R_FP (default: z_P points down)
  double depth_min_m = 0.03;  // tip at least this far beyond the trocar, m
  double depth_max_m = 0.27;  // and at most this far (shaft length − flange clearance), m
  double cone_max_rad = 1.0;  // max angle between shaft and port z, rad
  std::array<double, 3> workspace_min_F_m{0.30, -0.25, 0.0};  // tip target box, m (F)
  std::array<double, 3> workspace_max_F_m{0.80, 0.25, 0.37};  // −
  // A: console world W → follower base F (row-major 3×3, a rotation). p_s = p_s0 + s·A·Δp_m.
  std::array<double, 9> alignment_F_W{1, 0, 0, 0, 1, 0, 0, 0, 1};
  // Joint configuration the arm starts from (home), rad.
  std::array<double, 7> q_home_rad{
      0.0, 0.0, 0.0, -std::numbers::pi / 2.0, 0.0, std::numbers::pi / 2.0, std::numbers::pi / 4.0};
  template <class V>
  void visit(V& v) {
    v("trocar_F_m", trocar_F_m);
    v("port_F_xyzw", port_F_xyzw);
    v("depth_min_m", depth_min_m);
    v("depth_max_m", depth_max_m);
    v("cone_max_rad", cone_max_rad);
    v("workspace_min_F_m", workspace_min_F_m);
    v("workspace_max_F_m", workspace_max_F_m);
    v("alignment_F_W", alignment_F_W);
    v("q_home_rad", q_home_rad);
  }
};

struct FollowerConfig {
  AdapterConfig adapter;
  RcmConfig rcm;
  InstrumentConfig instrument;
  ArmConfig right;
  ArmConfig left;
  template <class V>
  void visit(V& v) {
    v("adapter", adapter);
    v("rcm", rcm);
    v("instrument", instrument);
    v("right", right);
    v("left", left);
  }
};

// Throws core::ConfigError naming the key if a value is out of its meaningful range.
void validate(const FollowerConfig& config, const char* source = "follower config");

}  // namespace openmaster::follower
