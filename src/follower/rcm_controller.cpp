#include "follower/rcm_controller.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <utility>

namespace openmaster::follower {

using core::Mat3;
using core::Vec3;

RcmController::RcmController(const RcmConfig& rcm, const ArmConfig& arm,
                             const InstrumentConfig& instrument)
    : cfg_(rcm), model_(instrument), port_(arm), tau_s_(rcm.effective_tau_s()) {
  for (int i = 0; i < kFr3Joints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    q_lo_[i] = kFr3QMin[k] + cfg_.position_margin_rad;
    q_hi_[i] = kFr3QMax[k] - cfg_.position_margin_rad;
    q_mid_[i] = 0.5 * (kFr3QMin[k] + kFr3QMax[k]);
    const double range = kFr3QMax[k] - kFr3QMin[k];
    inv_range2_[i] = 1.0 / (range * range);
  }
  set_tau(tau_s_);
  set_dead_time(rcm.effective_dead_time_s());
  reset(to_vector(arm.q_home_rad));
}

void RcmController::set_tau(double tau_s) {
  tau_s_ = tau_s;
  alpha_ = tau_s > 0.0 ? 1.0 - std::exp(-cfg_.dt_s / tau_s) : 1.0;
}

void RcmController::set_dead_time(double dead_time_s) {
  const double steps = std::round(std::max(0.0, dead_time_s) / cfg_.dt_s);
  delay_steps_ = static_cast<int>(std::min<double>(steps, kMaxDelaySteps));
  fill_delay(p_f_, roll_f_);
}

void RcmController::fill_delay(const Vec3& p, double roll) {
  for (Raw& r : delay_) r = Raw{p, roll};
  delay_head_ = 0;
}

void RcmController::measure(const Fr3Vector& q, Vec3& tip_F_m, double& roll_rad,
                            double& rcm_m) const {
  model_.forward(q, frames_);
  tip_F_m = frames_.p_FI;
  const Mat3 R_FS = frames_.X_FE.linear() * model_.R_ES();
  roll_rad = port_.coordinates(R_FS, tip_F_m).roll_rad;
  rcm_m = port_.line_distance_m(frames_.X_FE.translation(), frames_.X_FE.linear().col(2));
}

void RcmController::reset(const Fr3Vector& q_measured_rad) {
  q_c_ = q_measured_rad.cwiseMax(q_lo_).cwiseMin(q_hi_);
  frames_cmd_valid_ = false;
  double rcm = 0.0;
  measure(q_c_, p_raw_, roll_raw_, rcm);
  p_f_ = p_raw_;
  roll_f_ = roll_raw_;
  fill_delay(p_f_, roll_f_);
  hold_latched_ = true;
  target_ = link::ToolTarget{};
  target_.hold = true;
  out_ = RcmOutput{};
  out_.q_cmd_rad = q_c_;
  out_.tip_measured_F_m = p_raw_;
  out_.roll_measured_rad = roll_raw_;
  out_.rcm_deviation_m = rcm;
  out_.rcm_deviation_cmd_m = rcm;
  out_.tip_filtered_F_m = p_f_;
  out_.roll_filtered_rad = roll_f_;
}

void RcmController::set_target(const link::ToolTarget& target) { target_ = target; }

const Fr3Frames& RcmController::commanded_frames() {
  if (!frames_cmd_valid_) {
    model_.forward(q_c_, frames_cmd_);
    frames_cmd_valid_ = true;
  }
  return frames_cmd_;
}

const RcmOutput& RcmController::step(const FollowerFeedback& measured) {
  // Measured state.
  measure(measured.q_rad, out_.tip_measured_F_m, out_.roll_measured_rad, out_.rcm_deviation_m);

  // 1. Target shaping (a non-finite target is treated as a hold).
  const bool finite = std::isfinite(target_.tip_F_m[0]) && std::isfinite(target_.tip_F_m[1]) &&
                      std::isfinite(target_.tip_F_m[2]) && std::isfinite(target_.roll_rad);
  const bool hold = target_.hold || !finite;
  if (hold) {
    if (!hold_latched_) {
      // Hold where the instrument is now: latch the measured tip/roll and stop the filter there.
      p_raw_ = out_.tip_measured_F_m;
      roll_raw_ = out_.roll_measured_rad;
      p_f_ = p_raw_;
      roll_f_ = roll_raw_;
      fill_delay(p_f_, roll_f_);
      hold_latched_ = true;
    }
  } else {
    hold_latched_ = false;
    p_raw_ = Vec3(target_.tip_F_m[0], target_.tip_F_m[1], target_.tip_F_m[2]);
    roll_raw_ = std::clamp(target_.roll_rad, cfg_.roll_min_rad, cfg_.roll_max_rad);  // no windup
    // Delay line: write the newest raw target, read the one delay_steps_ periods old.
    const int n = static_cast<int>(delay_.size());
    delay_[static_cast<std::size_t>(delay_head_)] = Raw{p_raw_, roll_raw_};
    const int tail = (delay_head_ - delay_steps_ + n) % n;
    delay_head_ = (delay_head_ + 1) % n;
    const Raw& delayed = delay_[static_cast<std::size_t>(tail)];
    p_f_ += alpha_ * (delayed.p - p_f_);
    roll_f_ += alpha_ * (delayed.roll - roll_f_);
  }
  out_.holding = hold;

  // 2. Port coordinates with clamping.
  Vec3 u_F, p_tip;
  double depth = 0.0;
  bool clamped = false;
  if (!port_.shaft_for_tip(p_f_, u_F, p_tip, depth)) {
    // Degenerate (tip at the trocar): keep the current shaft axis.
    const Fr3Frames& f = commanded_frames();
    u_F = f.X_FE.linear().col(2);
    p_tip = f.p_FI;
    clamped = true;
  }
  clamped = clamped || (p_tip - p_f_).norm() > 1e-9;
  const double roll = std::clamp(roll_f_, cfg_.roll_min_rad, cfg_.roll_max_rad);
  clamped = clamped || roll != roll_f_;
  out_.clamped = clamped;
  out_.tip_filtered_F_m = p_tip;
  out_.roll_filtered_rad = roll;

  // 3. Desired flange pose.
  const Mat3 R_FS = port_.shaft_rotation(u_F, roll);
  const Mat3 R_FE_d = R_FS * model_.R_ES().transpose();
  const Vec3 p_FE_d = p_tip - model_.shaft_length_m() * u_F;

  // 4. Closed-loop DLS IK on q_c.
  const Fr3Frames& f = commanded_frames();
  Fr3Model::flange_jacobian(f, J_);
  core::Vec6 e;
  e.head<3>() = p_FE_d - f.X_FE.translation();
  e.tail<3>() = core::log_so3(R_FE_d * f.X_FE.linear().transpose());
  const core::Vec6 v = cfg_.clik_gain_per_s * e;
  const Fr3Vector dq0 = cfg_.nullspace_gain * (q_mid_ - q_c_).cwiseProduct(inv_range2_);
  Fr3Vector lo, hi;
  fr3_velocity_bounds(q_c_, lo, hi);

  // Joint-limit-aware solve: a joint that cannot move the way the solution asks (zero velocity
  // bound, or it would cross its position margin this step) is locked and the task is solved
  // again with the others, so a saturated joint never silently drops the trocar constraint.
  Fr3Vector active = Fr3Vector::Ones();
  Fr3Vector dq = Fr3Vector::Zero();
  for (int pass = 0; pass <= kFr3Joints; ++pass) {
    const Fr3Jacobian Ja = J_ * active.asDiagonal();
    Eigen::Matrix<double, 6, 6> JJt = Ja * Ja.transpose();
    JJt.diagonal().array() += cfg_.dls_lambda * cfg_.dls_lambda;
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(JJt);
    const Eigen::Matrix<double, kFr3Joints, 6> J_pinv =
        Ja.transpose() * ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
    const Eigen::Matrix<double, kFr3Joints, kFr3Joints> N =
        Eigen::Matrix<double, kFr3Joints, kFr3Joints>::Identity() - J_pinv * Ja;
    dq = (J_pinv * v + N * dq0.cwiseProduct(active)).cwiseProduct(active);
    bool locked = false;
    for (int i = 0; i < kFr3Joints; ++i) {
      if (active[i] == 0.0) continue;
      const double bound = (dq[i] >= 0.0 ? hi[i] : lo[i]) * cfg_.velocity_fraction;
      const double q_next = q_c_[i] + dq[i] * cfg_.dt_s;
      if (std::abs(bound) < 1e-9 || q_next < q_lo_[i] || q_next > q_hi_[i]) {
        active[i] = 0.0;
        locked = true;
      }
    }
    if (!locked) break;
  }

  // Velocity envelope: uniform scale (keeps the direction of the solution).
  double scale = 1.0;
  for (int i = 0; i < kFr3Joints; ++i) {
    if (active[i] == 0.0) continue;
    const double bound = (dq[i] >= 0.0 ? hi[i] : lo[i]) * cfg_.velocity_fraction;
    if (std::abs(dq[i]) > std::abs(bound)) scale = std::min(scale, std::abs(bound / dq[i]));
  }
  dq *= scale;
  out_.velocity_scale = scale;

  // Validate before commanding: a step that takes the commanded shaft line off the trocar
  // (beyond kRcmToleranceM and farther than it already is) is refused and the arm holds.
  const Fr3Vector q_next = (q_c_ + dq * cfg_.dt_s).cwiseMax(q_lo_).cwiseMin(q_hi_);
  model_.forward(q_next, frames_);
  const double rcm_next =
      port_.line_distance_m(frames_.X_FE.translation(), frames_.X_FE.linear().col(2));
  out_.unreachable = rcm_next > kRcmToleranceM && rcm_next > out_.rcm_deviation_cmd_m + 1e-9;
  const Fr3Vector q_prev = q_c_;
  if (!out_.unreachable) {
    q_c_ = q_next;
    std::swap(frames_cmd_, frames_);  // forward(q_next) is now forward(q_c_)
  }
  out_.q_cmd_rad = q_c_;
  out_.qd_cmd_rad_s = (q_c_ - q_prev) / cfg_.dt_s;
  out_.rcm_deviation_cmd_m =
      out_.unreachable
          ? port_.line_distance_m(frames_cmd_.X_FE.translation(), frames_cmd_.X_FE.linear().col(2))
          : rcm_next;
  return out_;
}

}  // namespace openmaster::follower
