#include "leader/wrist_controller.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "core/config.hpp"

namespace openmaster::leader {

BreakawayTable::BreakawayTable(const std::vector<BreakawayPoint>& points, double power)
    : power_(power) {
  if (points.empty()) throw core::ConfigError("BreakawayTable: expected at least one posture");
  for (const auto& p : points) {
    q_.push_back(p.q_rad);
    gravity_.push_back(
        {0.5 * (p.i_plus_a[0] + p.i_minus_a[0]), 0.5 * (p.i_plus_a[1] + p.i_minus_a[1])});
    friction_.push_back(
        {0.5 * (p.i_plus_a[0] - p.i_minus_a[0]), 0.5 * (p.i_plus_a[1] - p.i_minus_a[1])});
  }
}

BreakawayTable::Currents BreakawayTable::lookup(const std::array<double, 2>& q) const noexcept {
  Currents out;
  double wsum = 0.0;
  for (std::size_t k = 0; k < q_.size(); ++k) {
    const double dx = q[0] - q_[k][0];
    const double dy = q[1] - q_[k][1];
    const double d2 = dx * dx + dy * dy;
    if (d2 < 1e-18) {  // on a table posture: its values exactly
      out.gravity_a = gravity_[k];
      out.friction_a = friction_[k];
      return out;
    }
    const double w = std::pow(d2, -0.5 * power_);
    wsum += w;
    for (std::size_t a = 0; a < 2; ++a) {
      out.gravity_a[a] += w * gravity_[k][a];
      out.friction_a[a] += w * friction_[k][a];
    }
  }
  for (std::size_t a = 0; a < 2; ++a) {
    out.gravity_a[a] /= wsum;
    out.friction_a[a] /= wsum;
  }
  return out;
}

const char* wrist_axis_state_name(WristAxisState s) {
  switch (s) {
    case WristAxisState::kWaiting:
      return "waiting";
    case WristAxisState::kRest:
      return "rest";
    case WristAxisState::kAssist:
      return "assist";
    case WristAxisState::kCurrentOn:
      return "current_on";
    case WristAxisState::kOff:
      return "off";
    case WristAxisState::kFault:
      return "fault";
  }
  return "?";
}

const char* wrist_fault_name(WristFault f) {
  switch (f) {
    case WristFault::kNone:
      return "none";
    case WristFault::kNoFeedback:
      return "no_feedback";
    case WristFault::kStale:
      return "stale";
    case WristFault::kNonFinite:
      return "non_finite";
    case WristFault::kDriveError:
      return "drive_error";
  }
  return "?";
}

namespace {
WristConfig checked(const WristConfig& config, int axis) {
  if (axis != 0 && axis != 1) {
    throw core::ConfigError("WristAxisController: axis: expected 0 (q7) or 1 (q8), got " +
                            std::to_string(axis));
  }
  LeaderConfig whole;
  whole.wrist = config;
  validate(whole, "WristAxisController");
  return config;
}
}  // namespace

WristAxisController::WristAxisController(const WristConfig& config, int axis)
    : config_(checked(config, axis)),
      axis_(axis),
      table_(config.breakaway, config.idw_power),
      thermal_(config.thermal, config.rate_hz) {}

double WristAxisController::joint_angle(double motor_angle_rad) const {
  const auto& a = config_.axes[static_cast<std::size_t>(axis_)];
  return a.sign * (motor_angle_rad - a.zero_offset_rad);
}

WristFault WristAxisController::check(const devices::WristFeedback& fb, int64_t now_ns) const {
  if (fb.stamp_ns < 0) return WristFault::kNoFeedback;
  if (!std::isfinite(fb.angle_rad) || !std::isfinite(fb.velocity_rad_s) ||
      !std::isfinite(fb.current_a)) {
    return WristFault::kNonFinite;
  }
  if (fb.error_bits != 0) return WristFault::kDriveError;
  const double age_s = static_cast<double>(now_ns - fb.stamp_ns) * 1e-9;
  if (age_s > config_.stale_after_s) return WristFault::kStale;
  return WristFault::kNone;
}

double WristAxisController::update(const devices::WristFeedback& fb,
                                   const std::array<double, 2>& q_w, int64_t now_ns) noexcept {
  const auto& c = config_;
  double dt = 1.0 / c.rate_hz;
  if (last_now_ns_ >= 0)
    dt = std::clamp(static_cast<double>(now_ns - last_now_ns_) * 1e-9, 0.0, 0.1);
  last_now_ns_ = now_ns;

  const std::size_t ax = static_cast<std::size_t>(axis_);
  const WristFault fault = check(fb, now_ns);
  status_.fault = fault;
  status_.ok = fault == WristFault::kNone;

  // Heating current of the cycle that just ended: the drive's report when trusted, else the
  // previous command scaled by the reported/commanded ratio.
  double heat_a = c.current_ratio * last_command_a_;
  if (status_.ok && c.thermal.heating_current == HeatingCurrent::kReported) heat_a = fb.current_a;
  double reported_c = std::numeric_limits<double>::quiet_NaN();
  if (status_.ok && std::isfinite(fb.temperature_c) && fb.temperature_c > -40.0) {
    reported_c = fb.temperature_c;
    if (!thermal_seeded_ && c.thermal.use_reported_temperature) {
      thermal_.reset(std::max(fb.temperature_c, c.thermal.ambient_c));
    }
    thermal_seeded_ = true;
  }
  status_.thermal = thermal_.update(heat_a, dt, reported_c);

  double command = 0.0;
  if (!status_.ok) {
    // Unknown posture or motion: no current; the gate restarts closed.
    status_.state =
        fault == WristFault::kNoFeedback ? WristAxisState::kWaiting : WristAxisState::kFault;
    moving_ = false;
    gate_linear_ = 0.0;
    rest_timer_s_ = 0.0;
    velocity_filtered_ = 0.0;
  } else {
    const auto cur = table_.lookup(q_w);
    status_.gravity_a = cur.gravity_a[ax];
    status_.friction_a = cur.friction_a[ax];

    // Motion detection on the low-passed drive velocity, hysteresis + hold-off.
    const double alpha = 1.0 - std::exp(-2.0 * std::numbers::pi * c.gate.velocity_filter_hz * dt);
    velocity_filtered_ += alpha * (fb.velocity_rad_s - velocity_filtered_);
    const double speed = std::abs(velocity_filtered_);
    if (speed > c.gate.off_threshold_rad_s) direction_ = velocity_filtered_ > 0.0 ? 1.0 : -1.0;
    if (!moving_) {
      if (speed > c.gate.on_threshold_rad_s) {
        moving_ = true;
        rest_timer_s_ = 0.0;
      }
    } else if (speed < c.gate.off_threshold_rad_s) {
      rest_timer_s_ += dt;
      if (rest_timer_s_ >= c.gate.hold_off_s) moving_ = false;
    } else {
      rest_timer_s_ = 0.0;
    }
    if (moving_) {
      gate_linear_ = std::min(1.0, gate_linear_ + dt / c.gate.ramp_in_s);
    } else {
      gate_linear_ = std::max(0.0, gate_linear_ - dt / c.gate.ramp_out_s);
    }
    const double gate = gate_linear_ * gate_linear_ * (3.0 - 2.0 * gate_linear_);  // smoothstep
    status_.gate = gate;

    switch (c.mode) {
      case WristMode::kMotionGated:
        command = gate * (c.gravity_gain * status_.gravity_a +
                          c.friction_gain * status_.friction_a * direction_);
        status_.state = gate > 0.0 ? WristAxisState::kAssist : WristAxisState::kRest;
        break;
      case WristMode::kCurrentOn: {
        const double s = status_.gravity_a != 0.0 ? (status_.gravity_a > 0.0 ? 1.0 : -1.0)
                                                  : (direction_ != 0.0 ? direction_ : 1.0);
        command = s * c.current_on_a;
        status_.state = WristAxisState::kCurrentOn;
        break;
      }
      case WristMode::kOff:
        status_.state = WristAxisState::kOff;
        break;
    }
  }
  status_.velocity_rad_s = velocity_filtered_;
  const double limit = c.current_limit_a * status_.thermal.limit_fraction;
  command = std::clamp(command, -limit, limit);
  last_command_a_ = command;
  status_.command_a = command;
  status_.torque_nm = c.kt_nm_per_a * c.current_ratio * command;
  return command;
}

}  // namespace openmaster::leader
