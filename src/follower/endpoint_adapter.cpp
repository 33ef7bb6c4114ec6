#include "follower/endpoint_adapter.hpp"

#include <algorithm>
#include <cmath>

#include "core/units.hpp"

namespace openmaster::follower {

using core::Vec3;
using link::AdapterState;
using link::HoldReason;

namespace {
bool finite3(const std::array<double, 3>& a) {
  return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]);
}
}  // namespace

EndpointAdapter::EndpointAdapter(link::Side side, const AdapterConfig& adapter,
                                 const ArmConfig& arm)
    : side_(side),
      cfg_(adapter),
      port_(arm),
      tool_axis_T_(Vec3(adapter.tool_axis_T[0], adapter.tool_axis_T[1], adapter.tool_axis_T[2])
                       .normalized()),
      box_min_(arm.workspace_min_F_m[0], arm.workspace_min_F_m[1], arm.workspace_min_F_m[2]),
      box_max_(arm.workspace_max_F_m[0], arm.workspace_max_F_m[1], arm.workspace_max_F_m[2]),
      scale_(adapter.scale) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) A_(r, c) = arm.alignment_F_W[static_cast<std::size_t>(3 * r + c)];
  }
  target_.side = side_;
  target_.hold = true;
}

void EndpointAdapter::hold_at_measured(int64_t now_ns) {
  target_.stamp_ns = now_ns;
  target_.hold = true;
  target_.tip_F_m = {tip_meas_.x(), tip_meas_.y(), tip_meas_.z()};
  target_.roll_rad = roll_meas_;
  target_.jaw = jaw_;
}

void EndpointAdapter::enter_fault(HoldReason reason, int64_t now_ns) {
  state_ = AdapterState::kFault;
  reason_ = reason;
  release_seen_ = false;
  hold_at_measured(now_ns);
}

void EndpointAdapter::enable(int64_t now_ns) {
  if (state_ != AdapterState::kDisabled) return;
  state_ = AdapterState::kReleased;
  reason_ = HoldReason::kReleased;
  release_seen_ = false;
  have_seq_ = false;
  run_len_ = 0;
  last_valid_rx_ns_ = now_ns;
  last_accept_rx_ns_ = now_ns;
  if (follower_fault_) {
    enter_fault(HoldReason::kFollowerFault, now_ns);
    return;
  }
  hold_at_measured(now_ns);
}

void EndpointAdapter::disable() {
  state_ = AdapterState::kDisabled;
  reason_ = HoldReason::kDisabled;
  estop_ = false;
  second_source_ = false;
  release_seen_ = false;
  hold_at_measured(target_.stamp_ns);
}

void EndpointAdapter::estop() {
  estop_ = true;
  enter_fault(HoldReason::kEStop, target_.stamp_ns);
}

void EndpointAdapter::set_follower_fault(bool fault, int64_t now_ns) {
  follower_fault_ = fault;
  if (fault && state_ != AdapterState::kDisabled && !estop_) {
    enter_fault(HoldReason::kFollowerFault, now_ns);
  }
}

void EndpointAdapter::set_second_source(bool present, int64_t now_ns) {
  second_source_ = present;
  if (present && state_ != AdapterState::kDisabled && !estop_ && !follower_fault_) {
    enter_fault(HoldReason::kSecondSource, now_ns);
  }
}

void EndpointAdapter::set_unreachable(int64_t now_ns) {
  if (state_ == AdapterState::kEngaged) enter_fault(HoldReason::kWorkspace, now_ns);
}

bool EndpointAdapter::set_scale(double scale) {
  if (state_ == AdapterState::kEngaged) return false;
  if (!std::isfinite(scale) || scale < cfg_.scale_min || scale > cfg_.scale_max) return false;
  scale_ = scale;
  return true;
}

void EndpointAdapter::set_measured(const Vec3& tip_F_m, double roll_rad) {
  tip_meas_ = tip_F_m;
  roll_meas_ = roll_rad;
  if (state_ != AdapterState::kEngaged) {
    target_.tip_F_m = {tip_meas_.x(), tip_meas_.y(), tip_meas_.z()};
    target_.roll_rad = roll_meas_;
  }
}

HoldReason EndpointAdapter::check_stream(const link::MasterState& s) const {
  if (!finite3(s.position_W_m) || !std::isfinite(s.grasp) || !std::isfinite(s.wrist_rad[0]) ||
      !std::isfinite(s.wrist_rad[1])) {
    return HoldReason::kDecodeError;
  }
  const auto& o = s.orientation_W_xyzw;
  const double n2 = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] + o[3] * o[3];
  if (!std::isfinite(n2) || std::abs(std::sqrt(n2) - 1.0) > 1e-3) return HoldReason::kDecodeError;
  if (s.version != link::kMasterStateVersion ||
      (s.flags & link::master_flags::kReservedMask) != 0 || s.clutch > 1 || s.side != side_) {
    return HoldReason::kDecodeError;
  }
  if (!s.has(link::master_flags::kValid) || !s.has(link::master_flags::kArmOk)) {
    return HoldReason::kInvalidFlags;
  }
  return HoldReason::kNone;
}

void EndpointAdapter::update_jaw(const link::MasterState& s, double dt_s) {
  if (!s.has(link::master_flags::kGraspOk)) return;  // keep the last jaw command
  const double g = std::clamp(s.grasp, 0.0, 1.0);
  const double rate = jaw_slow_ ? cfg_.jaw_rate_engage_per_s : cfg_.jaw_rate_per_s;
  const double step = rate * dt_s;
  jaw_ += std::clamp(g - jaw_, -step, step);
  if (std::abs(g - jaw_) < cfg_.jaw_catch_up) jaw_slow_ = false;
}

void EndpointAdapter::update_wrist(const link::MasterState& s, double dt_s) {
  if (!s.has(link::master_flags::kWristOk)) return;  // keep the last wrist command
  const InstrumentWristMap& m = cfg_.instrument_wrist;
  const double q_p = s.wrist_rad[m.pitch_from == 0 ? 0 : 1];
  const double q_y = s.wrist_rad[m.pitch_from == 0 ? 1 : 0];
  const std::array<double, 2> want{
      std::clamp(m.pitch_sign * q_p + m.pitch_offset_rad, -m.pitch_max_rad, m.pitch_max_rad),
      std::clamp(m.yaw_sign * q_y + m.yaw_offset_rad, -m.yaw_max_rad, m.yaw_max_rad)};
  const double step = m.rate_rad_s * dt_s;
  // (A non-finite wrist angle never gets here: check_stream holds on it.)
  for (std::size_t k = 0; k < 2; ++k) wrist_[k] += std::clamp(want[k] - wrist_[k], -step, step);
}

AdapterEvent EndpointAdapter::on_decode_error(int64_t now_ns) {
  if (state_ == AdapterState::kDisabled) return AdapterEvent::kNone;
  if (estop_) return AdapterEvent::kNone;
  if (second_source_ && state_ == AdapterState::kFault) return AdapterEvent::kNone;
  enter_fault(HoldReason::kDecodeError, now_ns);
  return AdapterEvent::kFaulted;
}

AdapterEvent EndpointAdapter::tick(int64_t now_ns) {
  if (state_ == AdapterState::kDisabled) return AdapterEvent::kNone;
  AdapterEvent ev = AdapterEvent::kNone;
  if (now_ns - last_valid_rx_ns_ > core::s_to_ns(cfg_.stale_timeout_s) && !estop_ &&
      !(state_ == AdapterState::kFault && reason_ == HoldReason::kFollowerFault) &&
      !(state_ == AdapterState::kFault && second_source_)) {
    if (state_ != AdapterState::kFault) ev = AdapterEvent::kFaulted;
    enter_fault(HoldReason::kStale, now_ns);
  }
  if (state_ != AdapterState::kEngaged) hold_at_measured(now_ns);
  return ev;
}

AdapterEvent EndpointAdapter::on_master_state(const link::MasterState& s, int64_t now_ns) {
  if (state_ == AdapterState::kDisabled) return AdapterEvent::kNone;

  // Ordering: drop duplicates and reordered samples (uint32 wrap-around safe).
  int32_t d = 1;
  if (have_seq_) {
    d = static_cast<int32_t>(s.seq - last_seq_);
    if (d <= 0) {
      ++dropped_;
      run_len_ = run_len_ > 0 && s.seq == run_last_ + 1 ? run_len_ + 1 : 1;
      run_last_ = s.seq;
      if (run_len_ < kResyncSamples) return AdapterEvent::kDropped;
      // A restarted publisher: adopt its sequence. Never follow across the restart.
      ++resyncs_;
      run_len_ = 0;
      d = 1;
      if (state_ == AdapterState::kEngaged) {
        have_seq_ = true;
        last_seq_ = s.seq;
        enter_fault(HoldReason::kSequenceGap, now_ns);
        return AdapterEvent::kFaulted;
      }
    } else {
      run_len_ = 0;
    }
  }
  have_seq_ = true;
  last_seq_ = s.seq;
  if (d > 1) lost_ += static_cast<uint32_t>(d - 1);

  HoldReason bad = check_stream(s);
  if (bad == HoldReason::kNone && d - 1 > cfg_.max_lost_samples) bad = HoldReason::kSequenceGap;
  if (bad != HoldReason::kNone) {
    if (estop_) return AdapterEvent::kNone;
    const bool was_fault = state_ == AdapterState::kFault;
    if (!(was_fault && (reason_ == HoldReason::kFollowerFault || second_source_))) {
      enter_fault(bad, now_ns);
    }
    return was_fault ? AdapterEvent::kNone : AdapterEvent::kFaulted;
  }

  // A valid sample.
  const double dt_s = std::clamp(core::ns_to_s(now_ns - last_accept_rx_ns_), 0.0, 0.05);
  last_valid_rx_ns_ = now_ns;
  last_accept_rx_ns_ = now_ns;
  target_.source_seq = s.seq;
  target_.source_stamp_ns = s.stamp_ns;
  last_stamp_ns_ = s.stamp_ns;
  const Vec3 p_m(s.position_W_m[0], s.position_W_m[1], s.position_W_m[2]);
  const core::Quat R_m = core::Quat(s.orientation_W_xyzw[3], s.orientation_W_xyzw[0],
                                    s.orientation_W_xyzw[1], s.orientation_W_xyzw[2])
                             .normalized();
  const Vec3 p_m_prev = last_p_m_;
  last_p_m_ = p_m;
  const bool wrist_ok = s.has(link::master_flags::kWristOk);
  const bool engaged_in = s.engaged();
  bool engaging = false;

  switch (state_) {
    case AdapterState::kDisabled:
      return AdapterEvent::kNone;
    case AdapterState::kFault:
      if (estop_ || follower_fault_ || second_source_) {
        hold_at_measured(now_ns);
        return AdapterEvent::kAccepted;
      }
      if (!engaged_in) {
        state_ = AdapterState::kReleased;
        reason_ = HoldReason::kReleased;
        release_seen_ = true;
        hold_at_measured(now_ns);
        return AdapterEvent::kReleased;
      }
      reason_ = HoldReason::kNeedsReengage;
      hold_at_measured(now_ns);
      return AdapterEvent::kAccepted;
    case AdapterState::kReleased:
      if (!engaged_in) {
        release_seen_ = true;
        reason_ = HoldReason::kReleased;
        hold_at_measured(now_ns);
        return AdapterEvent::kAccepted;
      }
      if (!release_seen_) {
        reason_ = HoldReason::kNeedsReengage;
        hold_at_measured(now_ns);
        return AdapterEvent::kAccepted;
      }
      // Engage: take the anchors at the master's and the instrument's current poses.
      p_m0_ = p_m;
      p_s0_ = tip_meas_;
      R_m0_ = R_m;
      roll_0_ = roll_meas_;
      twist_last_ = 0.0;
      twist_acc_ = 0.0;
      wrist_ok_last_ = wrist_ok;
      jaw_slow_ = true;
      state_ = AdapterState::kEngaged;
      reason_ = HoldReason::kNone;
      engaging = true;
      break;
    case AdapterState::kEngaged:
      if (!engaged_in) {
        state_ = AdapterState::kReleased;
        reason_ = HoldReason::kReleased;
        release_seen_ = true;
        hold_at_measured(now_ns);
        return AdapterEvent::kReleased;
      }
      if ((p_m - p_m_prev).norm() > cfg_.max_jump_m * static_cast<double>(d)) {
        enter_fault(HoldReason::kJump, now_ns);
        return AdapterEvent::kFaulted;
      }
      break;
  }

  // Eq. 4.
  const Vec3 p_s = p_s0_ + scale_ * (A_ * (p_m - p_m0_));
  for (int i = 0; i < 3; ++i) {
    if (!(p_s[i] >= box_min_[i] && p_s[i] <= box_max_[i])) {
      enter_fault(HoldReason::kWorkspace, now_ns);
      return AdapterEvent::kFaulted;
    }
  }
  const Vec3 r_P = port_.R_FP().transpose() * (p_s - port_.p_FP());
  const double depth = r_P.norm();
  if (!(r_P.z() > 0.0) || depth < port_.depth_min_m() || depth > port_.depth_max_m()) {
    enter_fault(HoldReason::kInsertionDepth, now_ns);
    return AdapterEvent::kFaulted;
  }

  update_roll(R_m, wrist_ok);
  update_jaw(s, dt_s);
  update_wrist(s, dt_s);
  target_.stamp_ns = now_ns;
  target_.hold = false;
  target_.tip_F_m = {p_s.x(), p_s.y(), p_s.z()};
  target_.roll_rad = roll_0_ + cfg_.roll_sign * twist_acc_;
  target_.jaw = jaw_;
  return engaging ? AdapterEvent::kEngaged : AdapterEvent::kAccepted;
}

void EndpointAdapter::update_roll(const core::Quat& R_m, bool wrist_ok) {
  // Roll from the incremental twist about the tool axis only.
  if (wrist_ok) {
    if (!wrist_ok_last_) {
      // Wrist came back: re-anchor the twist so roll continues from where it was frozen.
      roll_0_ += cfg_.roll_sign * twist_acc_;
      R_m0_ = R_m;
      twist_last_ = 0.0;
      twist_acc_ = 0.0;
    }
    const double tw = core::swing_twist(R_m0_.conjugate() * R_m, tool_axis_T_).twist_angle;
    twist_acc_ += core::wrap_angle(tw - twist_last_);
    twist_last_ = tw;
  }
  wrist_ok_last_ = wrist_ok;
}

void EndpointAdapter::report(link::FollowerState& out) const {
  out.side = side_;
  out.state = state_;
  out.reason = reason_;
  out.last_master_seq = target_.source_seq;
  out.last_master_stamp_ns = last_stamp_ns_;
  out.tip_F_m = {tip_meas_.x(), tip_meas_.y(), tip_meas_.z()};
  out.target_F_m = target_.tip_F_m;
  out.roll_rad = roll_meas_;
  out.jaw = jaw_;
}

}  // namespace openmaster::follower
