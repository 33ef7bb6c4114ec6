#include "follower/follower_arm.hpp"

namespace openmaster::follower {

namespace {
const ArmConfig& arm_of(link::Side side, const FollowerConfig& c) {
  return side == link::Side::kRight ? c.right : c.left;
}
}  // namespace

FollowerArm::FollowerArm(link::Side side, const FollowerConfig& config, FollowerRobot& robot)
    : side_(side),
      robot_(robot),
      rcm_(config.rcm, arm_of(side, config), config.instrument),
      adapter_(side, config.adapter, arm_of(side, config)) {
  state_.side = side_;
}

bool FollowerArm::start(int64_t now_ns) {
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

bool FollowerArm::step(int64_t now_ns) {
  if (!started_) return false;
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
