#pragma once
// Simulated operator: one hand per console arm holding the handle through a 6-DoF spring–damper
// (applied as a wrench on the handle body), plus the grasp lever angle and the clutch pedal.
//
// Hand target X_WH(t) = [p_T0 + Δp(t), R_WT0 · Rx(roll(t)) · Ry(yaw(t))], where T0 is the tool
// pose at start(). roll turns the handle about T's x axis (the q7 direction), yaw about T's y
// axis (q8): the wrist twist. The wrench on the handle at T is
//   f = K_p·(p_H − p_T) + D_p·(v_H − v_T),  τ = K_r·log(R_WH·R_WTᵀ) + D_r·(ω_H − ω_T),
// clamped to max_force_n / max_torque_nm, and zero once the hand lets go.
//
// Scripts (seeded; Δp, roll, yaw, lever and pedal are all smooth or piecewise minimum-jerk):
//   hold          — hand stays at T0 (pedal pressed); optional seeded wrist twists.
//   line          — reversing line ±line_amplitude_m along line_direction (≈40 s bench motion).
//   circle        — circle of circle_radius_m in the horizontal plane.
//   free          — free 3-D motion: a seeded sum of sines per axis (≤ free_max_frequency_hz).
//   clutch_trials — clutch_trials times: engaged move out, pedal release, re-centre the hand
//                   by a requested distance in [recentre_min_m, recentre_max_m], re-press the
//                   pedal while the hand is still moving (at reengage_fraction of the move).
//   procedure     — long mixed session: engaged point-to-point moves at hand_speed_m_s with
//                   wrist rolls, grip movements at grip_rate_per_min, clutch releases at
//                   clutch_rate_per_min with log-normal re-centring (median recentre_median_m).
//                   The instrument (the sum of engaged hand moves, including the engaged end of
//                   each re-centring) stays within instrument_radius_m of its start: past half
//                   of it the moves turn back toward the start, and no move crosses it.
// Ground truth (target pose, engaged intention, holding, lever angle) is available per arm.
// update() allocates nothing; plans are built at construction.

#include <array>
#include <cstdint>
#include <vector>

#include "core/se3.hpp"
#include "sim/leader_world.hpp"
#include "sim/scheduler.hpp"

namespace openmaster::sim {

enum class OperatorScript { kHold, kLine, kCircle, kFree, kClutchTrials, kProcedure };

struct HandImpedanceConfig {
  double k_lin_n_per_m = 400.0;      // N/m, grip translational stiffness
  double d_lin_n_s_per_m = 12.0;     // N·s/m
  double k_rot_nm_per_rad = 2.0;     // N·m/rad, grip rotational stiffness
  double d_rot_nm_s_per_rad = 0.02;  // N·m·s/rad
  double max_force_n = 40.0;         // N
  double max_torque_nm = 1.5;        // N·m
  template <class V>
  void visit(V& v) {
    v("k_lin_n_per_m", k_lin_n_per_m);
    v("d_lin_n_s_per_m", d_lin_n_s_per_m);
    v("k_rot_nm_per_rad", k_rot_nm_per_rad);
    v("d_rot_nm_s_per_rad", d_rot_nm_s_per_rad);
    v("max_force_n", max_force_n);
    v("max_torque_nm", max_torque_nm);
  }
};

struct OperatorConfig {
  uint64_t seed = 7;
  OperatorScript script = OperatorScript::kLine;
  std::array<bool, kRigArms> hands = {true, true};  // which arms are held (R, L)
  double duration_s = 40.0;                         // s, script length (bench motions ≈40 s)
  double ramp_s = 1.5;                              // s, fade-in of periodic motions
  double pedal_press_at_s = 0.1;                    // s, first pedal press (engage)
  double let_go_at_s = -1.0;                        // s, hand releases the handle (< 0: never)
  HandImpedanceConfig hand;
  double lever_travel_deg = 19.53;  // deg, full opening → closure of the lever
  // hold: optional wrist twists (roll moves) every hold_twist_interval_s (0: none)
  double hold_twist_interval_s = 0.0;  // s
  double hold_twist_rad = 0.4;         // rad, |roll| of each twist target
  double hold_twist_s = 1.2;           // s, duration of each twist move
  // bench motions
  double line_amplitude_m = 0.04;                    // m
  double line_period_s = 8.0;                        // s
  std::array<double, 3> line_direction = {0, 1, 0};  // W, normalised internally
  double circle_radius_m = 0.03;                     // m
  double circle_period_s = 8.0;                      // s
  double free_amplitude_m = 0.03;                    // m per axis (sum of 3 sines)
  double free_max_frequency_hz = 0.25;               // Hz
  double twist_amplitude_rad = 0.3;                  // rad, roll oscillation of bench motions
  double twist_period_s = 10.0;                      // s
  double bench_grip_period_s = 6.0;                  // s, lever open/close cycle (0: none)
  // clutch trials
  int clutch_trials = 4;
  double recentre_min_m = 0.075;   // m
  double recentre_max_m = 0.14;    // m
  double recentre_s = 2.0;         // s, duration of the whole re-centring move
  double reengage_fraction = 0.7;  // of the re-centring move's duration, 0…1
  double engaged_move_s = 2.5;     // s, engaged move out before each release
  // procedure
  double clutch_rate_per_min = 2.0;   // 1/min, releases
  double grip_rate_per_min = 8.0;     // 1/min, close–open cycles
  double hand_speed_m_s = 0.03;       // m/s, mean speed of engaged moves
  double workspace_radius_m = 0.06;   // m, engaged hand targets within 2× this of the centre
  double instrument_radius_m = 0.09;  // m of hand motion: the instrument (the sum of engaged hand
                                      // moves) stays within this of its start (× scale at the tip)
  double recentre_median_m = 0.0565;  // m
  double roll_amplitude_rad = 0.75;   // rad (≈43°), per engaged move
  template <class V>
  void visit(V& v) {
    v("seed", seed);
    v.choice("script", script,
             {{"hold", OperatorScript::kHold},
              {"line", OperatorScript::kLine},
              {"circle", OperatorScript::kCircle},
              {"free", OperatorScript::kFree},
              {"clutch_trials", OperatorScript::kClutchTrials},
              {"procedure", OperatorScript::kProcedure}});
    v("hands", hands);
    v("duration_s", duration_s);
    v("ramp_s", ramp_s);
    v("pedal_press_at_s", pedal_press_at_s);
    v("let_go_at_s", let_go_at_s);
    v("hand", hand);
    v("lever_travel_deg", lever_travel_deg);
    v("hold_twist_interval_s", hold_twist_interval_s);
    v("hold_twist_rad", hold_twist_rad);
    v("hold_twist_s", hold_twist_s);
    v("line_amplitude_m", line_amplitude_m);
    v("line_period_s", line_period_s);
    v("line_direction", line_direction);
    v("circle_radius_m", circle_radius_m);
    v("circle_period_s", circle_period_s);
    v("free_amplitude_m", free_amplitude_m);
    v("free_max_frequency_hz", free_max_frequency_hz);
    v("twist_amplitude_rad", twist_amplitude_rad);
    v("twist_period_s", twist_period_s);
    v("bench_grip_period_s", bench_grip_period_s);
    v("clutch_trials", clutch_trials);
    v("recentre_min_m", recentre_min_m);
    v("recentre_max_m", recentre_max_m);
    v("recentre_s", recentre_s);
    v("reengage_fraction", reengage_fraction);
    v("engaged_move_s", engaged_move_s);
    v("clutch_rate_per_min", clutch_rate_per_min);
    v("grip_rate_per_min", grip_rate_per_min);
    v("hand_speed_m_s", hand_speed_m_s);
    v("workspace_radius_m", workspace_radius_m);
    v("instrument_radius_m", instrument_radius_m);
    v("recentre_median_m", recentre_median_m);
    v("roll_amplitude_rad", roll_amplitude_rad);
  }
};

// Hands-on input on top of the script, per arm (the live page's drag, keys and gamepad, or the
// practice scene's scripted operator): the hand target becomes
// X_WH = [p_script + offset_W_m, R_script · Rx(roll_rad) · Ry(yaw_rad)], so the handle is
// moved by the same spring–damper grip as a scripted hand (forces on the simulated handle, the
// controllers see what they would see with a person). Defaults leave the script unchanged.
struct HandsOnInput {
  core::Vec3 offset_W_m = core::Vec3::Zero();  // added to the scripted hand position, W, m
  double roll_rad = 0.0;  // extra twist about the hand's x axis (the q7 direction), rad
  double yaw_rad = 0.0;   // then about the hand's y axis (the q8 direction), rad
  int pedal = -1;         // −1 scripted pedal; 0 released; 1 pressed
  double lever_deg = -1;  // < 0 scripted lever; else lever angle, deg (0 = open)
};

// Ground truth of one hand at the last update().
struct OperatorTruth {
  Pose X_WH = Pose::Identity();              // hand target pose in W
  core::Vec3 v_WH = core::Vec3::Zero();      // target linear velocity, m/s
  bool holding = false;                      // hand on the handle
  bool engaged_intent = false;               // operator means to be engaged (pedal level)
  double lever_deg = 0.0;                    // lever angle, deg (0 = open)
  core::Vec3 force_W = core::Vec3::Zero();   // wrench applied on the handle, N
  core::Vec3 torque_W = core::Vec3::Zero();  // N·m
};

// One planned clutch re-centring (clutch_trials and procedure).
struct RecentrePlan {
  int arm = 0;
  double release_s = 0.0;    // script time of the pedal release, s
  double engage_s = 0.0;     // script time of the pedal press, s
  double requested_m = 0.0;  // hand displacement between release and press, m
};

class OperatorModel {
 public:
  // Throws core::ConfigError on inconsistent settings.
  OperatorModel(LeaderWorld& world, const OperatorConfig& config);

  // Anchors the hand targets at the current tool poses; script time 0 = now_ns.
  void start(int64_t now_ns);
  // One tick: sets handle wrenches, lever angles and pedal levels in the world. No allocation.
  void update(int64_t now_ns) noexcept;
  // Registers update() at every physics tick (call start() first or let the first tick do it).
  void attach(LockstepScheduler& scheduler);

  [[nodiscard]] const OperatorTruth& truth(int arm) const {
    return truth_[static_cast<std::size_t>(arm)];
  }
  [[nodiscard]] const std::vector<RecentrePlan>& recentres() const { return recentres_; }
  // Hands-on input for one arm, applied from the next update() on (same thread as update()).
  void set_hands_on(int arm, const HandsOnInput& input) noexcept {
    hands_on_[static_cast<std::size_t>(arm)] = input;
  }
  [[nodiscard]] const HandsOnInput& hands_on(int arm) const {
    return hands_on_[static_cast<std::size_t>(arm)];
  }
  // Hand target at script time t_s (pure function of the plan; for analysis and tests).
  [[nodiscard]] Pose target(int arm, double t_s) const;
  [[nodiscard]] double duration_s() const { return config_.duration_s; }
  [[nodiscard]] double script_time_s(int64_t now_ns) const;
  [[nodiscard]] const OperatorConfig& config() const { return config_; }

 private:
  struct Move {  // minimum-jerk move of the hand offset and twist over [t0, t1]
    double t0, t1;
    core::Vec3 p0, p1;
    double roll0, roll1;
  };
  struct Ramp {  // minimum-jerk scalar move (lever) over [t0, t1]
    double t0, t1, v0, v1;
  };
  struct Edge {
    double t;
    bool pressed;
  };
  struct Sine {
    core::Vec3 amplitude;  // m
    double omega;          // rad/s
    double phase;          // rad
  };
  struct Plan {
    std::vector<Move> moves;
    std::vector<Ramp> lever;
    std::vector<Edge> pedal;
    std::vector<Sine> sines;
    double roll_amplitude = 0.0, roll_omega = 0.0;
    double grip_omega = 0.0;
  };
  void build_plan(int arm, Rng& rng);
  void build_clutch_trials(int arm, Plan& plan, Rng& rng);
  void build_procedure(int arm, Plan& plan, Rng& rng);
  void offset(int arm, double t, core::Vec3& dp, double& roll, double& yaw) const;
  [[nodiscard]] double lever(int arm, double t) const;
  [[nodiscard]] bool pedal(int arm, double t) const;

  LeaderWorld& world_;
  OperatorConfig config_;
  core::Vec3 line_dir_ = core::Vec3::UnitY();
  std::array<Plan, kRigArms> plans_;
  std::array<Pose, kRigArms> X_WT0_;
  std::array<OperatorTruth, kRigArms> truth_;
  std::array<HandsOnInput, kRigArms> hands_on_{};
  std::vector<RecentrePlan> recentres_;
  int64_t start_ns_ = 0;
  bool started_ = false;
};

}  // namespace openmaster::sim
