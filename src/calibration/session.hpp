#pragma once
// The calibration session: the devices of one hand (device interfaces only, so the same code
// runs on the simulated console, the protocol emulators and the hardware), a tick that advances
// one control period, an operator who performs the manual actions, progress output, and the
// safety envelope every step runs inside.
//
// Safety (checked every tick by Session::step): |wrist current| ≤ limit (commands above it are
// refused, not clamped), wrist and arm velocities below their limits, arm joints inside their
// URDF limits (less a margin), interrupt flag. Any violation commands zero current / zero
// torque and throws Aborted; the procedures never write a configuration after an abort.

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "devices/clutch_pedal.hpp"
#include "devices/grasp_sensor.hpp"
#include "devices/leader_arm.hpp"
#include "devices/wrist_motor.hpp"
#include "leader/config.hpp"
#include "leader/console_model.hpp"

namespace openmaster::calibration {

// A step stopped before it finished (safety limit, device error, interrupt). Nothing is written.
class Aborted : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Manual actions a step asks for. On hardware a person does them (the CLI prints the text and
// waits for Enter); the simulated console performs them on the rig.
enum class Action : uint8_t {
  kHoldWrist,     // hold the handle still (wrist axes at stall)
  kReleaseAll,    // let go of the handle completely
  kAttachLoad,    // hang the known load at the known lever arm (Request::axis)
  kRemoveLoad,    // take the load off
  kGraspOpen,     // hold the grasp levers fully open
  kGraspClosed,   // hold the grasp levers fully closed
  kPressPedal,    // press the clutch pedal and keep it pressed
  kReleasePedal,  // release the pedal
  kGuideArm,      // take the arm by its links, bring it to Request::target_rad, hold it still
};
const char* action_name(Action a);

struct Request {
  Action action = Action::kReleaseAll;
  int axis = -1;                    // wrist axis (0 = q7, 1 = q8) for load actions
  double load_torque_nm = 0;        // kAttachLoad: m·g·r of the known load, N·m
  std::string text;                 // plain-language instruction
  devices::ArmVector target_rad{};  // kGuideArm: the posture of joints 1–6 to bring the arm to
  // The wrist keeps its hold (≤ 1 A) meanwhile: the person's hands are on the arm's links, away
  // from the handle (otherwise every request sets the wrist to zero current).
  bool keep_wrist_hold = false;
};

class Operator {
 public:
  virtual ~Operator() = default;
  // Performs / waits for the action. Returns when it is done.
  virtual void request(const Request& r) = 0;
};

struct Rig {
  devices::LeaderArm* arm = nullptr;  // may be null for steps that do not use it
  std::array<devices::WristMotor*, 2> wrist{};
  devices::GraspSensor* grasp = nullptr;
  devices::ClutchPedal* pedal = nullptr;
  // Advances time by one control period (sim: runs the scheduler; hardware: waits).
  std::function<void()> tick;
  std::function<int64_t()> now_ns;
  double period_s = 0.005;  // control period, s (200 Hz)
  Operator* op = nullptr;
  // One line of progress (may be empty).
  std::function<void(const std::string&)> progress;
  // Set asynchronously (SIGINT) to stop the step.
  const std::atomic<bool>* cancel = nullptr;
  bool hardware = false;  // instructions mention that a person holds / moves things
};

struct SafetyLimits {
  double wrist_current_limit_a = 1.5;       // |commanded| above → refused, A
  double wrist_velocity_limit_rad_s = 6.0;  // |v| above → abort, rad/s
  double arm_velocity_limit_rad_s = 1.5;    // |q̇| above → abort, rad/s
  double joint_limit_margin_rad = 0.05;     // stay this far inside the URDF limits, rad
  // Position hold of the arm while the wrist, grasp or pedal is calibrated (PD around the
  // posture + Eq. 1 feed-forward of the loaded config; stiff enough for an uncalibrated S_g).
  devices::ArmVector hold_kp_nm_per_rad{40, 40, 40, 15, 15, 8};
  devices::ArmVector hold_kd_nm_s_per_rad{2.0, 2.0, 2.0, 0.5, 0.5, 0.2};
  template <class V>
  void visit(V& v) {
    v("wrist_current_limit_a", wrist_current_limit_a);
    v("wrist_velocity_limit_rad_s", wrist_velocity_limit_rad_s);
    v("arm_velocity_limit_rad_s", arm_velocity_limit_rad_s);
    v("joint_limit_margin_rad", joint_limit_margin_rad);
    v("hold_kp_nm_per_rad", hold_kp_nm_per_rad);
    v("hold_kd_nm_s_per_rad", hold_kd_nm_s_per_rad);
  }
};

// One hand's session. Owns the console model (for the arm hold's gravity feed-forward and the
// joint limits). All commands go through it so the safety envelope always applies.
class Session {
 public:
  // base_dir: where relative model paths are resolved. Throws on a bad rig or model. The arm
  // (if any) is held at its current posture from the start.
  Session(Rig rig, const leader::LeaderConfig& config, const SafetyLimits& limits,
          const std::string& base_dir);
  ~Session();

  // Wrist current in motor sign, A. Refuses (Aborted) |current| above the limit.
  void set_wrist_current(int axis, double current_a);
  // Arm position hold at q_des (PD + Eq. 1 gravity feed-forward of the loaded config), or off.
  void hold_arm(const devices::ArmVector& q_des);
  void hold_arm_here();
  void release_arm();
  // The arm light in a person's hands: the loaded config's gravity term at the measured posture
  // and the hold's damping (an uncalibrated arm let go sinks slowly), no position hold.
  void float_arm();
  // Wrist position hold at its current posture (current PD, ≤ 1 A) while the arm moves, or off.
  void hold_wrist(bool on);
  // Arm trajectory point: PD on (q_des, v_des) + feed-forward. Checks q_des against the limits.
  void track_arm(const devices::ArmVector& q_des, const devices::ArmVector& v_des,
                 const devices::ArmVector& kp, const devices::ArmVector& kd);

  // Writes the pending commands, runs one tick, reads the devices, checks the limits.
  void step();
  // step() for duration_s.
  void run_for(double duration_s);
  // Zero current, zero torque (never throws).
  void stop() noexcept;
  void ask(const Request& r);
  void progress(const std::string& line) const;

  // Latest feedback.
  [[nodiscard]] const devices::WristFeedback& wrist(int axis) const {
    return wrist_fb_[static_cast<std::size_t>(axis)];
  }
  [[nodiscard]] const devices::ArmFeedback& arm() const { return arm_fb_; }
  [[nodiscard]] bool has_arm() const { return rig_.arm != nullptr; }
  // Wrist joint angles (configured sign and zero), rad.
  [[nodiscard]] std::array<double, 2> wrist_q() const;
  // Torque last commanded to the arm (kp·e + kd·ė + τ_ff), N·m.
  [[nodiscard]] const devices::ArmVector& arm_command_nm() const { return arm_tau_; }
  // Eq. (1) gravity term S_g·g(q) + τ_b of the loaded config at q (wrist from feedback).
  devices::ArmVector model_gravity(const devices::ArmVector& q, bool scaled);
  // The same at an explicit wrist posture q_w (q7, q8), rad.
  devices::ArmVector model_gravity(const devices::ArmVector& q, const std::array<double, 2>& q_w,
                                   bool scaled);
  [[nodiscard]] bool within_joint_limits(const devices::ArmVector& q) const;
  [[nodiscard]] double time_s() const;
  [[nodiscard]] const Rig& rig() const { return rig_; }
  [[nodiscard]] const leader::LeaderConfig& config() const { return config_; }
  [[nodiscard]] const SafetyLimits& limits() const { return limits_; }
  [[nodiscard]] leader::ConsoleModel& model() { return *model_; }
  [[nodiscard]] int64_t ticks() const { return ticks_; }
  // Wall (or simulated) time the last step() took from the previous one, ns: one period when
  // the loop kept its slot; more after a late cycle (a stalled host on hardware).
  [[nodiscard]] int64_t last_step_ns() const { return last_step_ns_; }

 private:
  void read_all();
  void check();
  [[noreturn]] void abort(const std::string& why);

  Rig rig_;
  leader::LeaderConfig config_;
  SafetyLimits limits_;
  std::unique_ptr<leader::ConsoleModel> model_;
  std::array<double, 2> wrist_cmd_{};
  std::array<devices::WristFeedback, 2> wrist_fb_{};
  devices::ArmFeedback arm_fb_{};
  enum class ArmMode { kOff, kHold, kTrack, kFloat } arm_mode_ = ArmMode::kOff;
  devices::ArmVector q_des_{}, v_des_{}, kp_{}, kd_{}, arm_tau_{};
  bool wrist_hold_ = false;
  std::array<double, 2> wrist_ref_{};
  int64_t t0_ns_ = 0;
  int64_t ticks_ = 0;
  int64_t last_tick_ns_ = -1, last_step_ns_ = 0;
};

// Writes text to path atomically: a temporary file beside it, fsync, rename. An interrupted
// write leaves the previous file untouched. Throws with the path on failure.
void write_file_atomic(const std::string& path, const std::string& text);
// to_yaml(config) + write_file_atomic, after validate() (throws with context on a bad result).
// `trailer` is appended as it is (the input's `unsafe_overrides:` line, if it had one).
void write_leader_config(const std::string& path, const leader::LeaderConfig& config,
                         const std::string& trailer = "");

// Process-wide interrupt flag set by the SIGINT handler install_sigint_handler() installs.
const std::atomic<bool>& interrupt_flag();
void install_sigint_handler();

}  // namespace openmaster::calibration
