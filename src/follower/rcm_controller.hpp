#pragma once
// 1 kHz RCM controller for one FR3 holding a straight instrument through a trocar
// (follower.md §3.2). Each step:
//   1. target shaping: zero-order hold of the latest ToolTarget, then (Response::kLag) a pure
//      delay of dead_time_s and a first-order lag p_f += a (p_raw − p_f), a = 1 − exp(−dt/tau);
//      Response::kFast uses neither;
//   2. port coordinates: tip → shaft axis u through the trocar (cone and depth clamped), roll;
//   3. desired flange pose: R_FE,d = R_FS R_ESᵀ, p_FE,d = p_f − L u;
//   4. closed-loop damped-least-squares IK on the commanded joints q_c with null-space joint
//      centring; a joint that cannot move as asked (velocity bound zero or position margin
//      reached) is locked and the task re-solved with the others; uniform scaling into the FR3
//      velocity envelope; the step is validated: if it would move the commanded shaft line
//      farther than kRcmToleranceM from the trocar (target not reachable through the port), q_c
//      does not move and RcmOutput::unreachable is set (FollowerArm then holds with a reason);
//   5. output q_c and its velocity for FollowerRobot::write.
// While the target holds, the controller latches the measured tip and roll at the hold's start
// and stays there (filter reset), so it never moves toward a stale or bad target.
// No allocation in step(); not thread-safe (one controller per arm, called from the 1 kHz loop).

#include <array>

#include "core/se3.hpp"
#include "follower/follower_config.hpp"
#include "follower/follower_robot.hpp"
#include "follower/fr3.hpp"
#include "follower/port.hpp"
#include "link/messages.hpp"

namespace openmaster::follower {

struct RcmOutput {
  Fr3Vector q_cmd_rad = Fr3Vector::Zero();           // commanded joints, within FR3 limits, rad
  Fr3Vector qd_cmd_rad_s = Fr3Vector::Zero();        // commanded joint velocity, rad/s
  core::Vec3 tip_measured_F_m = core::Vec3::Zero();  // FK of the measured joints, m
  double roll_measured_rad = 0.0;                    // measured instrument roll (port coords), rad
  double rcm_deviation_m = 0.0;                      // measured shaft line ↔ trocar distance, m
  double rcm_deviation_cmd_m = 0.0;                  // same for the commanded joints, m
  core::Vec3 tip_filtered_F_m = core::Vec3::Zero();  // shaped tip target after clamping, m
  double roll_filtered_rad = 0.0;                    // shaped roll target, rad
  double velocity_scale = 1.0;  // uniform scale applied to dq (1 = not saturated)
  bool holding = true;          // the target was a hold
  bool clamped = false;         // target clamped to cone/depth/roll range this step
  bool unreachable = false;     // the step was refused: it would take the shaft off the trocar
};

class RcmController {
 public:
  RcmController(const RcmConfig& rcm, const ArmConfig& arm, const InstrumentConfig& instrument);

  // Starts from measured joints: q_c = q, targets latched at the measured tip/roll (hold).
  void reset(const Fr3Vector& q_measured_rad);
  // Latest target from the adapter (≤ 200 Hz); held until the next one.
  void set_target(const link::ToolTarget& target);
  // Time constant of the lag response, s (> 0); tau ≤ 0 switches to the fast response.
  void set_tau(double tau_s);
  [[nodiscard]] double tau_s() const { return tau_s_; }
  // Pure target delay, s, clamped to [0, kMaxDelaySteps·dt]; 0 removes it.
  void set_dead_time(double dead_time_s);
  [[nodiscard]] double dead_time_s() const { return delay_steps_ * cfg_.dt_s; }
  static constexpr int kMaxDelaySteps = 512;
  // Largest commanded shaft-line distance from the trocar a step may create, m.
  static constexpr double kRcmToleranceM = 1e-3;
  // One control period with the measured state (only q is used). Returns the command.
  const RcmOutput& step(const FollowerFeedback& measured);

  [[nodiscard]] const RcmOutput& output() const { return out_; }
  [[nodiscard]] const Fr3Model& model() const { return model_; }
  [[nodiscard]] const Port& port() const { return port_; }
  // Measured tip and roll for a joint vector (FK), and the shaft-line distance from the trocar.
  void measure(const Fr3Vector& q, core::Vec3& tip_F_m, double& roll_rad, double& rcm_m) const;

 private:
  RcmConfig cfg_;
  Fr3Model model_;
  Port port_;
  Fr3Vector q_lo_, q_hi_, q_mid_, inv_range2_;
  double tau_s_;
  double alpha_ = 1.0;  // filter coefficient per step

  struct Raw {
    core::Vec3 p;
    double roll;
  };
  std::array<Raw, kMaxDelaySteps + 1> delay_{};  // ring of raw targets, one per step
  int delay_steps_ = 0;
  int delay_head_ = 0;
  void fill_delay(const core::Vec3& p, double roll);

  link::ToolTarget target_;
  bool hold_latched_ = false;
  core::Vec3 p_raw_ = core::Vec3::Zero();
  double roll_raw_ = 0.0;
  core::Vec3 p_f_ = core::Vec3::Zero();
  double roll_f_ = 0.0;
  Fr3Vector q_c_ = Fr3Vector::Zero();

  mutable Fr3Frames frames_;  // scratch
  // forward(q_c_), kept from the step that commanded q_c_ (the next step's IK starts from it).
  Fr3Frames frames_cmd_;
  bool frames_cmd_valid_ = false;
  const Fr3Frames& commanded_frames();
  Fr3Jacobian J_;
  RcmOutput out_;
};

}  // namespace openmaster::follower
