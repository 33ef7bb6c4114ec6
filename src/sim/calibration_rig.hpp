#pragma once
// The simulated console as a calibration rig (docs/calibration.md): one hand's devices on either
// backend — the simulated devices (SimConsole) or the real drivers against the protocol
// emulators (EmulatedConsole), both with the MuJoCo leader rig as plant — a tick that advances
// one 200 Hz control period on simulated time, and a simulated person who performs the manual
// actions a calibration step asks for:
//   hold_wrist()        grips the handle still (the operator model's hold with a firm grip),
//   release_all()       lets go completely (and takes any load off),
//   attach_load(k, τ)   hangs the known load as its torque τ about wrist joint k (+ direction),
//   remove_load()       takes it off,
//   set_grasp_lever()   holds the grasp lever at an angle, set_pedal() presses / releases.
// Each action is followed by settle_s of simulated time (a person takes a moment; on the
// emulated backend the wrist drives are kept commanded at zero current meanwhile, so their
// reply watchdogs hold, as the host loop does on hardware). The other
// hand's handle is left alone. This part knows nothing of the calibration procedures; the
// calibration command maps their requests onto these actions.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "core/clock.hpp"
#include "core/se3.hpp"
#include "sim/emulated_rig.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::sim {

// One hand's device interface pointers (owned by the rig).
struct HandDevices {
  devices::LeaderArm* arm = nullptr;
  std::array<devices::WristMotor*, kWristAxes> wrist{};
  devices::GraspSensor* grasp = nullptr;
  devices::ClutchPedal* pedal = nullptr;
};

// Axis of wrist joint `axis` (0 = q7, 1 = q8) of rig arm `arm` in W at the world's current
// posture (true chain): the direction a known load's torque acts along.
core::Vec3 wrist_axis_W(const LeaderWorld& world, int arm, int axis);

// A person moving the arm by its links to a posture and holding it there (the guided postures of
// `calibrate arm-gravity --guided`): a minimum-jerk path from where the arm was to the target at a
// person's pace, tracked by a damped joint-space impedance of the hands, plus the slow correction
// of someone who watches the shown error (an integral term, bounded to what 0.1 rad of error
// would exert), so the arm comes to rest on the target although the console's gravity model is
// not calibrated yet. The torques they exert on joints 1–6 (LeaderWorld::set_arm_hand_torque),
// N·m; torque_nm() is called once per physics step of dt_s.
class ArmGuide {
 public:
  ArmGuide(const PiperVector& from_rad, const PiperVector& to_rad, int64_t t0_ns);
  [[nodiscard]] PiperVector torque_nm(const PiperVector& q_rad, const PiperVector& qd_rad_s,
                                      int64_t now_ns, double dt_s) noexcept;
  // One physics step's hands on `arm` of `world`: its joints 1–6 read, torque_nm applied
  // (LeaderWorld::set_arm_hand_torque).
  void act(LeaderWorld& world, int arm, int64_t now_ns) noexcept;
  // Time to reach the target, s.
  [[nodiscard]] double duration_s() const { return duration_s_; }
  [[nodiscard]] const PiperVector& target_rad() const { return to_; }

  static constexpr double kPaceRadS = 0.6;  // peak joint speed of the move, rad/s
  static constexpr PiperVector kStiffnessNmPerRad{30, 30, 30, 8, 8, 4};
  static constexpr PiperVector kDampingNmSPerRad{3, 3, 3, 0.6, 0.6, 0.25};
  static constexpr double kCorrectionS = 0.5;  // integral time of the correction, s

 private:
  PiperVector from_, to_;
  PiperVector integral_rad_s_{};  // ∫ (reference − q) dt, rad·s
  int64_t t0_ns_;
  double duration_s_;
};

class CalibrationRig {
 public:
  // Simulated devices (SimConsole). arm: kArmRight or kArmLeft. Throws on a bad config.
  CalibrationRig(const SimConsoleConfig& config, int arm, const std::string& source_dir);
  // Real drivers against the protocol emulators (EmulatedConsole, config.devices with both
  // sides). Throws on a bad config or if the emulators cannot be set up.
  CalibrationRig(const EmulatedConsoleConfig& config, int arm, const std::string& source_dir);
  ~CalibrationRig();
  CalibrationRig(const CalibrationRig&) = delete;
  CalibrationRig& operator=(const CalibrationRig&) = delete;

  // This hand's devices, configured and active.
  [[nodiscard]] HandDevices hand() const { return hand_; }
  // One control period (5 ms) of simulated time.
  void tick() { scheduler_->run_for(kTickNs); }
  [[nodiscard]] int64_t now_ns() const { return clock_.now_ns(); }

  // The simulated person's actions (see the header comment).
  void hold_wrist();
  void release_all();
  void attach_load(int axis, double torque_nm);
  void remove_load();
  void set_grasp_lever_deg(double lever_deg);
  void set_pedal(bool pressed);
  // Takes the arm by its links, moves it to q_rad (joints 1–6) and keeps holding it there until
  // release_all(); returns once the move is done and the arm has settled.
  void guide_arm(const PiperVector& q_rad);
  double settle_s = 0.05;  // s of simulated time after each action

  // Axis of wrist joint `axis` (0 = q7, 1 = q8) in W at the current posture (true chain).
  [[nodiscard]] core::Vec3 wrist_axis_W(int axis) const;

  [[nodiscard]] bool emulated() const { return emulated_ != nullptr; }
  LeaderWorld& world() { return *world_; }
  [[nodiscard]] const LeaderWorld& world() const { return *world_; }
  LockstepScheduler& scheduler() { return *scheduler_; }
  core::SimClock& clock() { return clock_; }
  [[nodiscard]] int arm() const { return arm_; }
  // The backend (exactly one is set).
  SimConsole* sim_console() { return sim_.get(); }
  EmulatedConsole* emulated_console() { return emulated_.get(); }

  static constexpr int64_t kTickNs = 5'000'000;

 private:
  void start(const ConsoleDevices& all);
  void settle();
  void clear_wrench();
  void hand_tick(int64_t now_ns);

  int arm_;
  core::SimClock clock_;
  std::unique_ptr<SimConsole> sim_;
  std::unique_ptr<EmulatedConsole> emulated_;
  LeaderWorld* world_ = nullptr;
  std::unique_ptr<LockstepScheduler> scheduler_;
  std::unique_ptr<OperatorModel> grip_;
  std::unique_ptr<ArmGuide> guide_;
  HandDevices hand_;
  int load_axis_ = 1;
  double load_nm_ = 0.0;
};

}  // namespace openmaster::sim
