#pragma once
// One hand of the console as a unit: its four devices and every operator-side controller, run as
// one 200-Hz cycle (read devices → arm Eq. 1, wrist law, grasp, clutch → write devices →
// master-state estimate). The same class runs on simulated devices, protocol emulators and real
// hardware: only the devices passed in differ. cycle() never allocates or blocks.

#include <array>
#include <string>

#include "devices/clutch_pedal.hpp"
#include "devices/grasp_sensor.hpp"
#include "devices/leader_arm.hpp"
#include "devices/wrist_motor.hpp"
#include "leader/arm_controller.hpp"
#include "leader/config.hpp"
#include "leader/console_model.hpp"
#include "leader/grasp.hpp"
#include "leader/master_state.hpp"
#include "leader/wrist_controller.hpp"

namespace openmaster::leader {

struct ConsoleHandDevices {
  devices::LeaderArm* arm = nullptr;
  std::array<devices::WristMotor*, 2> wrist{};  // q7 axis, q8 axis
  devices::GraspSensor* grasp = nullptr;
  devices::ClutchPedal* pedal = nullptr;
};

class ConsoleHand {
 public:
  // base_dir resolves relative model paths (the URDF). Throws on bad config or missing devices.
  ConsoleHand(const LeaderConfig& config, const std::string& base_dir, ConsoleHandDevices devices);

  // configure() and activate() every device (setup: may throw with the device's name).
  void activate();
  // Zero current and torque, then deactivate every device. Never throws.
  void deactivate() noexcept;

  // One control cycle at now_ns. Returns the new master sample.
  const MasterSample& cycle(int64_t now_ns) noexcept;

  [[nodiscard]] const LeaderConfig& config() const { return config_; }
  [[nodiscard]] Side side() const { return config_.side; }
  [[nodiscard]] const MasterSample& sample() const { return estimator_.sample(); }
  [[nodiscard]] const core::Pose& X_WT() const { return estimator_.X_WT(); }
  [[nodiscard]] const devices::ArmFeedback& arm_feedback() const { return arm_fb_; }
  [[nodiscard]] const devices::MitCommand& arm_command() const { return arm_cmd_; }
  [[nodiscard]] const ArmStatus& arm_status() const { return arm_.status(); }
  [[nodiscard]] const devices::WristFeedback& wrist_feedback(int axis) const {
    return wrist_fb_[static_cast<std::size_t>(axis)];
  }
  [[nodiscard]] const WristAxisStatus& wrist_status(int axis) const {
    return wrist_[static_cast<std::size_t>(axis)].status();
  }
  [[nodiscard]] const std::array<double, 2>& wrist_joint_rad() const { return q_w_; }
  [[nodiscard]] const devices::GraspSample& grasp_sample() const { return grasp_sample_; }
  [[nodiscard]] const GraspStatus& grasp_status() const { return grasp_.status(); }
  [[nodiscard]] const ClutchStatus& clutch_status() const { return clutch_.status(); }
  [[nodiscard]] bool pedal_edge_this_cycle() const { return pedal_edges_ > 0; }
  void set_wrist_mode(WristMode mode);

  // Scales what cycle() sends — the arm's feed-forward torque (gravity compensation and bias)
  // and the wrist currents — by `gain`, clamped to [0, 1], and blends the arm's damping from the
  // damped hold's (hold_kd_nm_s_per_rad, at 0) to the controller's (at 1): the safe start ramps it
  // 0 → 1. With sag_speed_rad_s > 0 the damping is at least (1 − gain)·|g_j(q)| / sag_speed, so
  // the gravity not yet compensated moves no joint faster than that. The controllers themselves
  // run unscaled (their state and the master state are the same).
  void set_output_gain(double gain, double sag_speed_rad_s = 0.0) noexcept;
  [[nodiscard]] double output_gain() const noexcept { return gain_; }
  // One cycle of damped hold instead of the controllers (safe stop, a runaway at start): reads
  // the devices, sends the arm a pure damping command (kp 0, kd = the arm config's
  // hold_kd_nm_s_per_rad, no feed-forward) and zero wrist current. Never allocates or blocks.
  void damped_hold_cycle(int64_t now_ns) noexcept;

 private:
  LeaderConfig config_;
  ConsoleHandDevices devices_;
  ConsoleModel gravity_model_;
  ConsoleModel kinematics_model_;
  ArmController arm_;
  std::array<WristAxisController, 2> wrist_;
  GraspNormalizer grasp_;
  ClutchDebouncer clutch_;
  MasterStateEstimator estimator_;

  devices::ArmFeedback arm_fb_;
  devices::MitCommand arm_cmd_;
  std::array<devices::WristFeedback, 2> wrist_fb_{};
  std::array<double, 2> q_w_{};
  devices::GraspSample grasp_sample_;
  int64_t pedal_alive_ns_ = -1;
  int pedal_edges_ = 0;
  double gain_ = 1.0;
  double sag_speed_rad_s_ = 0.0;  // the start ramp's sag limit (0: none), rad/s
};

}  // namespace openmaster::leader
