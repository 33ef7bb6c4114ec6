#pragma once
// The simulated leader rig: both console arms (PiPER joints 1–6 + wrist q7, q8) in one MuJoCo
// world. Frames: W = rig world (z up, gravity −z), B_a = base of arm a, T = tool point (handle).
//
// How the world is built (documented choice): the console-arm URDF is parsed ONCE with the same
// loader the controllers use (model::Chain::from_urdf_file with the configured ChainOptions,
// grasp gear joints locked and folded into link_2dof). That nominal chain is what a controller
// believes. Each arm then gets a "true" chain: a seeded perturbation of every moving body's mass,
// COM and inertia plus an unmodelled handle payload. MJCF is generated from the true chains (one
// hinge per joint, explicit full inertials, no geometry, contacts off), so the physics and the
// controller's model differ exactly by the configured, seeded gap — nothing else.
//
// Drives:
//  - PiPER joints (MIT model): each physics step the drive applies
//      τ = scale_j · clamp(kp·(p_des − q) + kd·(v_des − q̇) + τ_ff, ±effort_limit_j)
//    where scale_j is the seeded drive-side torque scale (the gap S_g absorbs). Joint damping,
//    Coulomb friction (MuJoCo frictionloss) and rotor armature are part of the truth.
//  - Wrist axes: WristMotorModel (current → torque, heat); joint torque = motor_sign · τ_motor.
//    Break-away friction: static friction `stiction` while |q̇| < stick_velocity, Coulomb
//    friction above it (frictionloss switched per step), plus viscous damping.
// Operator: a wrench on the handle body (set_handle_wrench), applied as xfrc_applied.
// Grasp lever angle and pedal levels are rig inputs set by the operator model and sampled by
// the simulated devices.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/se3.hpp"
#include "devices/leader_arm.hpp"
#include "model/chain.hpp"
#include "model/model_config.hpp"
#include "sim/leader_motor.hpp"

struct mjModel_;
struct mjData_;

namespace openmaster::sim {

using core::Pose;

inline constexpr int kRigArms = 2;  // 0 = right hand, 1 = left hand
inline constexpr int kArmRight = 0;
inline constexpr int kArmLeft = 1;
inline constexpr int kRigArmDof = 8;  // joints 1–6 + q7, q8
inline constexpr int kWristAxes = 2;
using RigVector = std::array<double, kRigArmDof>;
using PiperVector = devices::ArmVector;  // joints 1–6

// The seeded gap between the controller's model and the physics, and the rig's friction.
struct RigTruthConfig {
  uint64_t seed = 1;
  double mass_error_frac = 0.05;     // 1, each body's mass × (1 + U(−e, e))
  double com_error_m = 0.003;        // m, each COM coordinate + U(−e, e)
  double inertia_error_frac = 0.10;  // 1, each body's inertia × (1 + U(−e, e))
  double payload_kg = 0.004;         // kg, unmodelled point mass at T (207 g weighed vs 203 g)
  double payload_error_kg = 0.004;   // kg, + U(−e, e) per arm
  // PiPER drive-side torque scale (delivered / commanded) per joint, U(lo, hi) per arm/joint.
  std::array<double, 2> drive_scale_range = {0.45, 1.0};
  PiperVector joint_damping_nms = {0.02, 0.02, 0.02, 0.01, 0.01, 0.005};    // N·m·s/rad
  PiperVector joint_friction_nm = {0.15, 0.15, 0.12, 0.06, 0.06, 0.04};     // N·m, Coulomb
  PiperVector joint_armature_kgm2 = {0.05, 0.05, 0.03, 0.01, 0.01, 0.005};  // kg·m², rotor
  PiperVector effort_limit_nm = {10, 10, 10, 10, 10, 10};  // N·m, drive clamp (sim assumption)
  // Wrist axes q7, q8: break-away friction that exceeds gravity at every calibration posture
  // (the 13 roll/yaw postures at the arm's home posture q0, where q7 gravity reaches ≈0.019 N·m)
  // and still breaks away against gravity below the MF4005's torque at 1.5 A commanded
  // (0.0613 N·m/A × 0.631 × 1.5 A = 0.058 N·m): 0.029 + 0.019 ≤ 0.058 (docs/calibration.md).
  std::array<double, 2> wrist_stiction_nm = {0.029, 0.014};  // N·m
  std::array<double, 2> wrist_coulomb_nm = {0.020, 0.010};   // N·m
  std::array<double, 2> wrist_viscous_nms = {0.002, 0.001};  // N·m·s/rad
  std::array<double, 2> wrist_armature_kgm2 = {5e-5, 5e-5};  // kg·m², MF4005 rotor
  double wrist_stick_velocity_rad_s = 0.02;                  // rad/s, stick/slip switch
  std::array<double, 2> wrist_motor_sign = {-1.0, -1.0};     // joint = sign · motor (s7, s8), ±1
  template <class V>
  void visit(V& v) {
    v("seed", seed);
    v("mass_error_frac", mass_error_frac);
    v("com_error_m", com_error_m);
    v("inertia_error_frac", inertia_error_frac);
    v("payload_kg", payload_kg);
    v("payload_error_kg", payload_error_kg);
    v("drive_scale_range", drive_scale_range);
    v("joint_damping_nms", joint_damping_nms);
    v("joint_friction_nm", joint_friction_nm);
    v("joint_armature_kgm2", joint_armature_kgm2);
    v("effort_limit_nm", effort_limit_nm);
    v("wrist_stiction_nm", wrist_stiction_nm);
    v("wrist_coulomb_nm", wrist_coulomb_nm);
    v("wrist_viscous_nms", wrist_viscous_nms);
    v("wrist_armature_kgm2", wrist_armature_kgm2);
    v("wrist_stick_velocity_rad_s", wrist_stick_velocity_rad_s);
    v("wrist_motor_sign", wrist_motor_sign);
  }
};

struct ArmPlacementConfig {
  std::array<double, 3> base_xyz_m = {0.0, 0.0, 0.0};    // X_WB translation, m
  std::array<double, 3> base_rpy_rad = {0.0, 0.0, 0.0};  // X_WB rotation (fixed-axis rpy), rad
  RigVector q0_rad = {0.0, 1.2, -1.0, 0.0, 0.2, 0.0, 0.0, 0.0};  // initial posture, rad
  template <class V>
  void visit(V& v) {
    v("base_xyz_m", base_xyz_m);
    v("base_rpy_rad", base_rpy_rad);
    v("q0_rad", q0_rad);
  }
};

struct LeaderWorldConfig {
  double physics_rate_hz = 1000.0;  // Hz; one world step per scheduler tick
  model::ArmModelConfig chain;      // the controller's arm model (same URDF, same loader options)
  RigTruthConfig truth;
  WristMotorConfig wrist_motor;
  std::array<ArmPlacementConfig, kRigArms> arms = {
      ArmPlacementConfig{
          {0.0, -0.30, 0.0}, {0.0, 0.0, 0.0}, {0.0, 1.2, -1.0, 0.0, 0.2, 0.0, 0.0, 0.0}},
      ArmPlacementConfig{
          {0.0, 0.30, 0.0}, {0.0, 0.0, 0.0}, {0.0, 1.2, -1.0, 0.0, 0.2, 0.0, 0.0, 0.0}}};
  template <class V>
  void visit(V& v) {
    v("physics_rate_hz", physics_rate_hz);
    v("chain", chain);
    v("truth", truth);
    v("wrist_motor", wrist_motor);
    v("right", arms[0]);
    v("left", arms[1]);
  }
};

// What the rig's PiPER drives of one arm did in the last step (for recording / tests).
struct DriveOutput {
  PiperVector tau_cmd_nm{};      // clamped command (what the drive believes it applies), N·m
  PiperVector tau_applied_nm{};  // scale · command (what the joint receives), N·m
};

class LeaderWorld {
 public:
  // Builds the world. Relative URDF paths are resolved against source_dir. Throws on errors.
  explicit LeaderWorld(const LeaderWorldConfig& config, const std::string& source_dir = ".");
  ~LeaderWorld();
  LeaderWorld(const LeaderWorld&) = delete;
  LeaderWorld& operator=(const LeaderWorld&) = delete;

  // One physics step of 1/physics_rate_hz. Allocation-free.
  void step();
  // Back to the initial state (q0, zero velocity, motors reset, time 0).
  void reset();

  [[nodiscard]] double dt_s() const { return dt_s_; }
  [[nodiscard]] double time_s() const;
  [[nodiscard]] int64_t steps() const { return steps_; }

  // Models: the controller's (nominal, parsed from the URDF) and each arm's truth.
  [[nodiscard]] const model::Chain& nominal_chain() const { return *nominal_; }
  [[nodiscard]] const model::Chain& true_chain(int arm) const { return *truth_[idx(arm)]; }
  // Seeded drive-side torque scale of arm's joints 1–6.
  [[nodiscard]] const PiperVector& drive_scale(int arm) const { return drive_scale_[idx(arm)]; }
  [[nodiscard]] const Pose& X_WB(int arm) const { return X_WB_[idx(arm)]; }
  [[nodiscard]] const LeaderWorldConfig& config() const { return config_; }

  // Joint state of one arm (8 joints), rad and rad/s.
  [[nodiscard]] RigVector q(int arm) const;
  [[nodiscard]] RigVector qd(int arm) const;
  void set_state(int arm, const RigVector& q, const RigVector& qd);
  // Tool point pose and spatial velocity (linear, angular) in W (from the last step).
  [[nodiscard]] Pose X_WT(int arm) const;
  [[nodiscard]] core::Vec6 V_WT(int arm) const;

  // Inputs.
  void set_mit_command(int arm, const devices::MitCommand& command) noexcept;
  void set_drives_enabled(int arm, bool enabled) noexcept;  // disabled: zero torque
  WristMotorModel& wrist_motor(int arm, int axis) { return motors_[idx(arm)][idx2(axis)]; }
  [[nodiscard]] const WristMotorModel& wrist_motor(int arm, int axis) const {
    return motors_[idx(arm)][idx2(axis)];
  }
  // Hand wrench on the handle: force f_W (N) at point p_W (m), torque tau_W (N·m), in W.
  void set_handle_wrench(int arm, const core::Vec3& f_W, const core::Vec3& tau_W,
                         const core::Vec3& p_W) noexcept;
  // A person's hands on the arm's links (moving the arm by hand, as a guided calibration does),
  // as the generalized forces they exert on joints 1–6, N·m; added to the drives' torques.
  void set_arm_hand_torque(int arm, const PiperVector& tau_nm) noexcept {
    hand_tau_[idx(arm)] = tau_nm;
  }
  void set_grasp_lever_deg(int arm, double lever_deg) noexcept { lever_deg_[idx(arm)] = lever_deg; }
  [[nodiscard]] double grasp_lever_deg(int arm) const { return lever_deg_[idx(arm)]; }
  void set_pedal(int arm, bool pressed) noexcept { pedal_[idx(arm)] = pressed; }
  [[nodiscard]] bool pedal(int arm) const { return pedal_[idx(arm)]; }

  [[nodiscard]] const DriveOutput& drive_output(int arm) const { return drive_out_[idx(arm)]; }
  // True gravity torque of arm's 8 joints at its current posture (what holds it static), N·m.
  [[nodiscard]] RigVector true_gravity(int arm) const;

  // The generated MJCF (for inspection / saving).
  [[nodiscard]] const std::string& mjcf() const { return mjcf_; }
  [[nodiscard]] const mjModel_* mj_model() const { return m_; }
  [[nodiscard]] const mjData_* mj_data() const { return d_; }

 private:
  static std::size_t idx(int arm) { return static_cast<std::size_t>(arm); }
  static std::size_t idx2(int axis) { return static_cast<std::size_t>(axis); }
  // MuJoCo's position and velocity stages (mj_step1) of the current state, with the wrist
  // friction its joint speeds select; step() then only needs mj_step2.
  void position_stage();
  bool position_stage_fresh_ = false;

  LeaderWorldConfig config_;
  double dt_s_ = 0.001;
  int64_t steps_ = 0;
  std::unique_ptr<model::Chain> nominal_;
  std::array<std::unique_ptr<model::Chain>, kRigArms> truth_;
  std::array<PiperVector, kRigArms> drive_scale_{};
  std::array<Pose, kRigArms> X_WB_;
  std::string mjcf_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  std::array<std::array<int, kRigArmDof>, kRigArms> qadr_{}, dadr_{};
  std::array<int, kRigArms> handle_body_{}, tool_site_{};
  std::array<devices::MitCommand, kRigArms> command_{};
  std::array<bool, kRigArms> enabled_{true, true};
  std::array<std::array<WristMotorModel, kWristAxes>, kRigArms> motors_;
  std::array<DriveOutput, kRigArms> drive_out_{};
  std::array<std::array<double, 6>, kRigArms> wrench_{};  // xfrc (force, torque about COM)
  std::array<PiperVector, kRigArms> hand_tau_{};          // on joints 1–6, N·m
  std::array<double, kRigArms> lever_deg_{};
  std::array<bool, kRigArms> pedal_{};
};

// Builds the true chain of one arm from the nominal chain (exposed for tests/calibration).
model::Chain perturb_chain(const model::Chain& nominal, const RigTruthConfig& truth, uint64_t seed,
                           double* payload_kg_out = nullptr);

}  // namespace openmaster::sim
