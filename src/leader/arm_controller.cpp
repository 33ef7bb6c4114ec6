#include "leader/arm_controller.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::leader {

const char* arm_state_name(ArmState s) {
  switch (s) {
    case ArmState::kWaiting:
      return "waiting";
    case ArmState::kActive:
      return "active";
    case ArmState::kGravityHold:
      return "gravity_hold";
    case ArmState::kDampedHold:
      return "damped_hold";
  }
  return "?";
}

const char* arm_fault_name(ArmFault f) {
  switch (f) {
    case ArmFault::kNone:
      return "none";
    case ArmFault::kNoFeedback:
      return "no_feedback";
    case ArmFault::kStale:
      return "stale";
    case ArmFault::kNonFinite:
      return "non_finite";
    case ArmFault::kStatusBits:
      return "status_bits";
    case ArmFault::kNotEnabled:
      return "not_enabled";
    case ArmFault::kVelocity:
      return "velocity";
    case ArmFault::kGravityModel:
      return "gravity_model";
  }
  return "?";
}

namespace {
ArmControlConfig checked(const ArmControlConfig& config) {
  LeaderConfig whole;
  whole.arm = config;
  validate(whole, "ArmController");
  return config;
}
}  // namespace

ArmController::ArmController(const ArmControlConfig& config, ArmGravity& gravity)
    : config_(checked(config)), gravity_(gravity) {}

ArmFault ArmController::check(const devices::ArmFeedback& fb, int64_t now_ns) const {
  if (fb.stamp_ns < 0) return ArmFault::kNoFeedback;
  for (int j = 0; j < devices::kArmJoints; ++j) {
    const auto i = static_cast<std::size_t>(j);
    if (!std::isfinite(fb.q_rad[i]) || !std::isfinite(fb.qd_rad_s[i])) return ArmFault::kNonFinite;
  }
  if ((fb.status_bits & config_.fault_status_mask) != 0) return ArmFault::kStatusBits;
  if (config_.require_enabled && (fb.status_bits & devices::arm_status::kEnabled) == 0) {
    return ArmFault::kNotEnabled;
  }
  for (double v : fb.qd_rad_s) {
    if (std::abs(v) > config_.max_velocity_rad_s) return ArmFault::kVelocity;
  }
  const double age_s = static_cast<double>(now_ns - fb.stamp_ns) * 1e-9;
  if (age_s > config_.stale_after_s) return ArmFault::kStale;
  return ArmFault::kNone;
}

const ArmStatus& ArmController::update(const devices::ArmFeedback& fb,
                                       const std::array<double, 2>& q_w, int64_t now_ns,
                                       devices::MitCommand& out) noexcept {
  const auto& c = config_;
  ArmFault fault = check(fb, now_ns);
  ArmVector g{};
  if (fault == ArmFault::kNone) {
    ConsoleVector q;
    for (int j = 0; j < devices::kArmJoints; ++j) q[j] = fb.q_rad[static_cast<std::size_t>(j)];
    q[6] = q_w[0];
    q[7] = q_w[1];
    bool finite_g = gravity_.gravity(q, g);
    for (double x : g) finite_g = finite_g && std::isfinite(x);
    if (!finite_g) fault = ArmFault::kGravityModel;
  }
  status_.fault = fault;
  if (fault != ArmFault::kNone) status_.last_fault = fault;
  status_.clamped = false;

  if (fault == ArmFault::kNone) {
    if (status_.invalid_since_ns >= 0 || valid_since_ns_ < 0) valid_since_ns_ = now_ns;
    status_.invalid_since_ns = -1;
    status_.last_valid_stamp_ns = fb.stamp_ns;
    status_.gravity_nm = g;
    for (std::size_t i = 0; i < g.size(); ++i) {
      hold_ff_nm_[i] = c.gravity_scale[i] * g[i] + c.bias_torque_nm[i];
    }
    have_valid_ = true;
    // Leaving the damped hold needs recover_after_s of valid feedback (the hold target stays
    // where the hold began); from any other state Eq. (1) resumes at once.
    const bool recovering =
        status_.state == ArmState::kDampedHold &&
        static_cast<double>(now_ns - valid_since_ns_) * 1e-9 < c.recover_after_s;
    if (!recovering) {
      status_.state = ArmState::kActive;
      status_.q_hold_rad = fb.q_rad;
    }
  } else {
    if (status_.invalid_since_ns < 0) status_.invalid_since_ns = now_ns;
    valid_since_ns_ = -1;
    if (!have_valid_) {
      status_.state = ArmState::kWaiting;
    } else if (status_.state != ArmState::kDampedHold &&
               static_cast<double>(now_ns - status_.invalid_since_ns) * 1e-9 < c.gravity_hold_s) {
      status_.state = ArmState::kGravityHold;
    } else {
      status_.state = ArmState::kDampedHold;
    }
  }
  status_.ok = status_.state == ArmState::kActive;

  out = devices::MitCommand{};
  switch (status_.state) {
    case ArmState::kWaiting:
      // Nothing known about the arm: zero torque, zero gains.
      status_.torque_nm = {};
      break;
    case ArmState::kActive:
      for (std::size_t i = 0; i < out.tau_ff_nm.size(); ++i) {
        const double tau = hold_ff_nm_[i] - c.damping_nm_s_per_rad[i] * fb.qd_rad_s[i];
        status_.torque_nm[i] = tau;
        const double lim = c.torque_limit_nm[i];
        out.tau_ff_nm[i] = std::clamp(tau, -lim, lim);
        status_.clamped = status_.clamped || out.tau_ff_nm[i] != tau;
        out.v_des_rad_s[i] = fb.qd_rad_s[i];
        out.p_des_rad[i] = fb.q_rad[i];
      }
      break;
    case ArmState::kGravityHold:
      for (std::size_t i = 0; i < out.tau_ff_nm.size(); ++i) {
        const double lim = c.torque_limit_nm[i];
        status_.torque_nm[i] = hold_ff_nm_[i];
        out.tau_ff_nm[i] = std::clamp(hold_ff_nm_[i], -lim, lim);
        out.p_des_rad[i] = status_.q_hold_rad[i];
      }
      break;
    case ArmState::kDampedHold:
      for (std::size_t i = 0; i < out.tau_ff_nm.size(); ++i) {
        const double lim = c.torque_limit_nm[i];
        const double ff = c.hold_keep_gravity ? hold_ff_nm_[i] : 0.0;
        status_.torque_nm[i] = ff;
        out.tau_ff_nm[i] = std::clamp(ff, -lim, lim);
        out.p_des_rad[i] = status_.q_hold_rad[i];
        out.kp[i] = c.hold_kp_nm_per_rad[i];
        out.kd[i] = c.hold_kd_nm_s_per_rad[i];
      }
      break;
  }
  return status_;
}

}  // namespace openmaster::leader
