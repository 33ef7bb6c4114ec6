#include "follower/follower_arm.hpp"

#include <cmath>

namespace openmaster::follower {

namespace {
const ArmConfig& arm_of(link::Side side, const FollowerConfig& c) {
  return side == link::Side::kRight ? c.right : c.left;
}
}  // namespace

FollowerArm::FollowerArm(link::Side side, const FollowerConfig& config, FollowerRobot& robot)
    : side_(side),
      robot_(robot),
      tool_(robot.tool_endpoint()),
      rcm_(config.rcm, arm_of(side, config), config.instrument),
      adapter_(side, config.adapter, arm_of(side, config)) {
  state_.side = side_;
}

bool FollowerArm::start(int64_t now_ns) {
  if (tool_ != nullptr) {
    if (!tool_->read_tool(tool_measured_)) return false;
    core::Vec3 tip;
    double roll = 0.0;
    tool_to_port(tool_measured_, tip, roll, state_.rcm_deviation_m);
    adapter_.set_measured(tip, roll);
    adapter_.set_follower_fault(false, now_ns);
    adapter_.enable(now_ns);
    adapter_.report(state_);
    state_.stamp_ns = now_ns;
    read_ok_ = true;
    started_ = true;
    return true;
  }
  if (!robot_.read(fb_)) return false;
  rcm_.reset(fb_.q_rad);
  adapter_.set_measured(rcm_.output().tip_measured_F_m, rcm_.output().roll_measured_rad);
  adapter_.set_follower_fault(fb_.fault, now_ns);
  adapter_.enable(now_ns);
  adapter_.report(state_);
  state_.stamp_ns = now_ns;
  state_.rcm_deviation_m = rcm_.output().rcm_deviation_m;
  read_ok_ = true;
  started_ = true;
  return true;
}

void FollowerArm::stop() {
  adapter_.disable();
  rcm_.set_target(adapter_.target());
}

AdapterEvent FollowerArm::on_master_state(const link::MasterState& sample, int64_t now_ns) {
  const AdapterEvent ev = adapter_.on_master_state(sample, now_ns);
  rcm_.set_target(adapter_.target());
  return ev;
}

AdapterEvent FollowerArm::on_decode_error(int64_t now_ns) {
  const AdapterEvent ev = adapter_.on_decode_error(now_ns);
  rcm_.set_target(adapter_.target());
  return ev;
}

void FollowerArm::tool_to_port(const ToolPose& pose, core::Vec3& tip_F_m, double& roll_rad,
                               double& rcm_m) const {
  const Port& port = rcm_.port();
  tip_F_m = port.p_FP() + port.R_FP() * pose.p_PI_m;
  const core::Mat3 R_FS = port.R_FP() * pose.R_PS.toRotationMatrix();
  roll_rad = port.coordinates(R_FS, tip_F_m).roll_rad;
  rcm_m = port.line_distance_m(tip_F_m, R_FS.col(2));
}

bool FollowerArm::port_to_tool(const link::ToolTarget& target, ToolPose& pose) const {
  const Port& port = rcm_.port();
  const core::Vec3 tip(target.tip_F_m[0], target.tip_F_m[1], target.tip_F_m[2]);
  if (!tip.allFinite() || !std::isfinite(target.roll_rad)) return false;
  core::Vec3 u, clamped;
  double depth = 0.0;
  if (!port.shaft_for_tip(tip, u, clamped, depth)) return false;
  const core::Mat3 R_FS = port.shaft_rotation(u, target.roll_rad);
  pose.p_PI_m = port.R_FP().transpose() * (clamped - port.p_FP());
  pose.R_PS = core::Quat(port.R_FP().transpose() * R_FS).normalized();
  return true;
}

// One 1 kHz period of an arm that owns its RCM.
bool FollowerArm::step_tool(int64_t now_ns) {
  const bool ok = tool_->read_tool(tool_measured_);
  read_ok_ = ok;
  endpoint_fault_ = ok ? EndpointFault::kNone : robot_.endpoint_fault();
  if (!ok && endpoint_fault_ == EndpointFault::kNone) endpoint_fault_ = EndpointFault::kNoFeedback;
  if (ok) {
    core::Vec3 tip;
    double roll = 0.0;
    tool_to_port(tool_measured_, tip, roll, state_.rcm_deviation_m);
    adapter_.set_measured(tip, roll);
  }
  adapter_.set_follower_fault(!ok, now_ns);
  adapter_.tick(now_ns);
  const link::ToolTarget& target = adapter_.target();
  const link::AdapterState st = adapter_.state();
  bool servo = ok && st == link::AdapterState::kEngaged && !target.hold;
  if (servo && !port_to_tool(target, tool_servo_)) {
    adapter_.set_unreachable(now_ns);
    servo = false;
  }
  const bool jaw =
      ok && (st == link::AdapterState::kEngaged || st == link::AdapterState::kReleased);
  const bool written = tool_->write_tool(tool_servo_, servo, adapter_.target().jaw, jaw);
  if (!written) adapter_.set_follower_fault(true, now_ns);
  adapter_.report(state_);
  state_.stamp_ns = now_ns;
  ++state_.seq;
  return ok && written;
}

bool FollowerArm::step(int64_t now_ns) {
  if (!started_) return false;
  if (tool_ != nullptr) return step_tool(now_ns);
  bool ok = robot_.read(fb_);
  // Feedback back after an endpoint fault: the controller restarts from the measured joints, so
  // its first command is where the arm is (the adapter stays held until a new engagement).
  if (ok && !read_ok_) rcm_.reset(fb_.q_rad);
  read_ok_ = ok;
  endpoint_fault_ = ok ? EndpointFault::kNone : robot_.endpoint_fault();
  if (!ok && endpoint_fault_ == EndpointFault::kNone) endpoint_fault_ = EndpointFault::kNoFeedback;
  if (ok && fb_.fault) endpoint_fault_ = EndpointFault::kRobotFault;
  adapter_.set_follower_fault(!ok || fb_.fault, now_ns);
  adapter_.tick(now_ns);
  rcm_.set_target(adapter_.target());
  const RcmOutput& out = rcm_.step(fb_);
  if (out.unreachable) {
    adapter_.set_unreachable(now_ns);
    rcm_.set_target(adapter_.target());
  }
  robot_.set_jaw(adapter_.target().jaw);
  robot_.set_instrument_wrist(adapter_.instrument_wrist_rad());
  ok = robot_.write(out.q_cmd_rad, out.qd_cmd_rad_s) && ok;
  if (!ok) adapter_.set_follower_fault(true, now_ns);
  adapter_.set_measured(out.tip_measured_F_m, out.roll_measured_rad);

  adapter_.report(state_);
  state_.stamp_ns = now_ns;
  ++state_.seq;
  state_.rcm_deviation_m = out.rcm_deviation_m;
  return ok;
}

}  // namespace openmaster::follower
