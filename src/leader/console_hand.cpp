#include "leader/console_hand.hpp"

#include <algorithm>
#include <cmath>

#include <stdexcept>

namespace openmaster::leader {

namespace {
const ConsoleHandDevices& checked(const ConsoleHandDevices& d) {
  if (d.arm == nullptr || d.wrist[0] == nullptr || d.wrist[1] == nullptr || d.grasp == nullptr ||
      d.pedal == nullptr) {
    throw std::invalid_argument(
        "ConsoleHand: every device (arm, two wrist axes, grasp, pedal) is required");
  }
  return d;
}
}  // namespace

ConsoleHand::ConsoleHand(const LeaderConfig& config, const std::string& base_dir,
                         ConsoleHandDevices devices)
    : config_(config),
      devices_(checked(devices)),
      gravity_model_(config.model, base_dir),
      kinematics_model_(config.model, base_dir),
      arm_(config.arm, gravity_model_),
      wrist_{WristAxisController(config.wrist, 0), WristAxisController(config.wrist, 1)},
      grasp_(config.grasp),
      clutch_(config.clutch),
      estimator_(config.side,
                 pose_from_xyz_rpy(config.placement.base_xyz_m, config.placement.base_rpy_rad),
                 kinematics_model_) {
  validate(config, "ConsoleHand");
}

void ConsoleHand::activate() {
  devices::Device* all[] = {devices_.arm, devices_.wrist[0], devices_.wrist[1], devices_.grasp,
                            devices_.pedal};
  for (devices::Device* d : all) {
    try {
      if (d->state() == devices::DeviceState::kUnconfigured) d->configure();
      d->activate();
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string(d->name()) + ": " + e.what());
    }
  }
}

void ConsoleHand::deactivate() noexcept {
  (void)devices_.wrist[0]->write_current(0.0);
  (void)devices_.wrist[1]->write_current(0.0);
  devices::MitCommand zero;
  (void)devices_.arm->write(zero);
  devices::Device* all[] = {devices_.arm, devices_.wrist[0], devices_.wrist[1], devices_.grasp,
                            devices_.pedal};
  for (devices::Device* d : all) d->deactivate();
}

void ConsoleHand::set_output_gain(double gain, double sag_speed_rad_s) noexcept {
  gain_ = gain < 0.0 ? 0.0 : (gain > 1.0 ? 1.0 : gain);
  sag_speed_rad_s_ = sag_speed_rad_s > 0.0 ? sag_speed_rad_s : 0.0;
}

void ConsoleHand::damped_hold_cycle(int64_t /*now_ns*/) noexcept {
  (void)devices_.arm->read(arm_fb_);
  for (std::size_t i = 0; i < 2; ++i) (void)devices_.wrist[i]->read(wrist_fb_[i]);
  devices::MitCommand hold;
  hold.kd = config_.arm.hold_kd_nm_s_per_rad;
  hold.p_des_rad = arm_fb_.q_rad;  // kp is 0: the position only keeps the frame well-formed
  arm_cmd_ = hold;
  (void)devices_.arm->write(hold);
  for (std::size_t i = 0; i < 2; ++i) (void)devices_.wrist[i]->write_current(0.0);
}

void ConsoleHand::set_wrist_mode(WristMode mode) {
  for (auto& w : wrist_) w.set_mode(mode);
}

const MasterSample& ConsoleHand::cycle(int64_t now_ns) noexcept {
  // 1. Read every device.
  const bool have_arm = devices_.arm->read(arm_fb_);
  for (std::size_t i = 0; i < 2; ++i) (void)devices_.wrist[i]->read(wrist_fb_[i]);
  q_w_ = {wrist_[0].joint_angle(wrist_fb_[0].angle_rad),
          wrist_[1].joint_angle(wrist_fb_[1].angle_rad)};
  const bool have_grasp = devices_.grasp->read(grasp_sample_);
  pedal_edges_ = 0;
  devices::PedalEvent event;
  while (devices_.pedal->poll(event)) {
    clutch_.push(event);
    ++pedal_edges_;
  }
  if (devices_.pedal->state() == devices::DeviceState::kActive) pedal_alive_ns_ = now_ns;

  // 2. Controllers, 3. commands.
  const ArmStatus& arm_status = arm_.update(arm_fb_, q_w_, now_ns, arm_cmd_);
  if (gain_ < 1.0) {
    // The start ramp: from the damped hold to the controllers — the feed-forward scaled in, the
    // hold's damping faded out, and at least the damping that keeps the still uncompensated
    // gravity, (1 − gain)·g(q), from moving a joint faster than the sag speed: the arm sinks
    // slowly into the operator's hand while its compensation comes in.
    // The drive's damping term kd·(v_des − q̇) carries both: the controller's, scaled by the
    // gain, about its v_des, and the ramp's about zero speed, in one kd and one v_des.
    for (std::size_t j = 0; j < arm_cmd_.kd.size(); ++j) {
      arm_cmd_.tau_ff_nm[j] *= gain_;
      double extra = (1.0 - gain_) * config_.arm.hold_kd_nm_s_per_rad[j];
      if (sag_speed_rad_s_ > 0.0) {
        extra =
            std::max(extra, (1.0 - gain_) * std::abs(arm_status.gravity_nm[j]) / sag_speed_rad_s_);
      }
      const double own = gain_ * arm_cmd_.kd[j];
      arm_cmd_.kd[j] = own + extra;
      arm_cmd_.v_des_rad_s[j] =
          own + extra > 0.0 ? own * arm_cmd_.v_des_rad_s[j] / (own + extra) : 0.0;
    }
  }
  (void)devices_.arm->write(arm_cmd_);
  for (std::size_t i = 0; i < 2; ++i) {
    (void)devices_.wrist[i]->write_current(gain_ * wrist_[i].update(wrist_fb_[i], q_w_, now_ns));
  }
  const GraspStatus& grasp = grasp_.update(grasp_sample_, have_grasp, now_ns);
  const ClutchStatus& clutch = clutch_.update(now_ns, pedal_alive_ns_);

  // 4. Master state.
  EstimatorInput in;
  in.now_ns = now_ns;
  in.arm = have_arm ? &arm_fb_ : nullptr;
  in.arm_status = &arm_status;
  in.wrist_rad = q_w_;
  in.wrist_ok = {wrist_[0].status().ok, wrist_[1].status().ok};
  in.wrist_stamp_ns = {wrist_fb_[0].stamp_ns, wrist_fb_[1].stamp_ns};
  in.grasp = &grasp;
  in.clutch = &clutch;
  return estimator_.update(in);
}

}  // namespace openmaster::leader
