#include "session/practice_operator.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace openmaster::session {

namespace {

void check(bool ok, const char* prefix, const char* key, double value, const char* want) {
  if (!ok) {
    throw std::invalid_argument(fmt::format("{}.{}: {} (expected {})", prefix, key, value, want));
  }
}

constexpr double kMaxTwistRad = 1.5;  // rad, the handle's extra roll or yaw at most

core::Vec3 clamp_norm(const core::Vec3& v, double max) {
  const double n = v.norm();
  return n > max ? core::Vec3(v * (max / n)) : v;
}

}  // namespace

void validate(const PracticeOperatorConfig& c, const char* prefix) {
  check(c.pieces >= 0 && c.pieces <= 16, prefix, "pieces", c.pieces, "0 … 16");
  check(c.max_attempts >= 1, prefix, "max_attempts", c.max_attempts, ">= 1");
  check(c.start_s >= 0.0, prefix, "start_s", c.start_s, ">= 0");
  check(c.gain_per_s > 0.0 && c.gain_per_s <= 5.0, prefix, "gain_per_s", c.gain_per_s,
        "(0, 5] (the loop closes through the follower's ≈ 230 ms response)");
  check(c.hand_speed_m_s > 0.0 && c.hand_speed_m_s <= 0.5, prefix, "hand_speed_m_s",
        c.hand_speed_m_s, "(0, 0.5]");
  check(c.reach_m > 0.0, prefix, "reach_m", c.reach_m, "> 0");
  check(c.recentre_to_m >= 0.0 && c.recentre_to_m < c.reach_m, prefix, "recentre_to_m",
        c.recentre_to_m, "[0, reach_m)");
  check(c.settle_m > 0.0, prefix, "settle_m", c.settle_m, "> 0");
  check(c.settle_s >= 0.0, prefix, "settle_s", c.settle_s, ">= 0");
  check(c.move_timeout_s > c.settle_s, prefix, "move_timeout_s", c.move_timeout_s, "> settle_s");
  check(c.hover_m > 0.0, prefix, "hover_m", c.hover_m, "> 0");
  check(c.lift_m > 0.0, prefix, "lift_m", c.lift_m, "> 0");
  check(c.jaw_wait_s >= 0.0, prefix, "jaw_wait_s", c.jaw_wait_s, ">= 0");
  check(c.press_speed_m_s > 0.0, prefix, "press_speed_m_s", c.press_speed_m_s, "> 0");
  check(c.force_fraction > 0.0 && c.force_fraction <= 1.0, prefix, "force_fraction",
        c.force_fraction, "(0, 1]");
  check(c.hold_s >= 0.0, prefix, "hold_s", c.hold_s, ">= 0");
  check(c.wrist_gain_per_s > 0.0, prefix, "wrist_gain_per_s", c.wrist_gain_per_s, "> 0");
  check(c.wrist_rate_rad_s > 0.0, prefix, "wrist_rate_rad_s", c.wrist_rate_rad_s, "> 0");
  check(c.lever_closed_deg > 0.0, prefix, "lever_closed_deg", c.lever_closed_deg, "> 0");
}

PracticeOperator::PracticeOperator(const sim::FollowerWorld& world,
                                   const follower::FollowerConfig& follower,
                                   const PracticeOperatorConfig& config)
    : world_(world), config_(config), wrist_map_(follower.adapter.instrument_wrist) {
  if (!world.practice()) {
    throw std::invalid_argument(
        "practice operator: the follower world is not the practice scene "
        "(follower_world.practice.enabled)");
  }
  validate(config_, "practice_operator");
  if (config_.pieces > world.piece_count()) {
    throw std::invalid_argument(
        fmt::format("practice_operator.pieces: {} (the scene has {} pieces)", config_.pieces,
                    world.piece_count()));
  }
  for (std::size_t a = 0; a < 2; ++a) {
    const auto& A = (a == 0 ? follower.right : follower.left).alignment_F_W;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) R_FW_[a](r, c) = A[static_cast<std::size_t>(3 * r + c)];
    }
    scale_[a] = follower.adapter.scale;
  }
  const sim::PracticeConfig& pc = world.config().practice;
  tip_past_grip_m_ = 0.4 * pc.instrument.jaw_length_m;  // the grip point is 60 % along the jaws
  board_top_m_ = pc.objects.board_center_m[2];
  // The sac's top element (the retraction's contact), as it rests at the start.
  const int n = world.tissue().elements;
  for (int i = 0; i < n; ++i) {
    if (world.tissue_element_S(i).z() > world.tissue_element_S(retraction_element_).z()) {
      retraction_element_ = i;
    }
  }
  if (n > 0) retraction_top_S_ = world.tissue_element_S(retraction_element_);
  if (n == 0) hands_[1].phase = Phase::kDone;  // no tissue, no retraction
  if (config_.pieces == 0) hands_[0].phase = Phase::kDone;
}

core::Vec3 PracticeOperator::point_S(int hand) const {
  const sim::InstrumentTruth it = world_.instrument_truth(hand);
  const sim::Pose X_SF = world_.X_SF(hand);
  const core::Vec3 grip = X_SF * it.grip_F;
  if (hand == 0) return grip;
  return grip + tip_past_grip_m_ * (X_SF.linear() * it.jaw_axis_F);
}

void PracticeOperator::enter(Hand& h, Phase p, double t_s) noexcept {
  h.phase = p;
  h.phase_s = t_s;
  h.settled_s = -1.0;
  static constexpr std::array<const char*, 12> kNames{"wait", "approach", "descend", "close",
                                                      "lift", "carry",    "lower",   "release",
                                                      "rise", "press",    "hold",    "done"};
  h.truth.phase = kNames[static_cast<std::size_t>(p)];
  if (p == Phase::kDone && !h.truth.done) {
    h.truth.done = true;
    h.truth.done_s = t_s;
  }
}

bool PracticeOperator::track(int hand, Hand& h, double t_s, double dt_s, bool engaged) noexcept {
  const auto a = static_cast<std::size_t>(hand);
  const core::Vec3 e_S = h.goal_S - point_S(hand);
  if (engaged && !h.clutching) {
    const core::Vec3 e_F = world_.X_SF(hand).linear().transpose() * e_S;
    const core::Vec3 v_W = clamp_norm(config_.gain_per_s * (R_FW_[a].transpose() * e_F) / scale_[a],
                                      config_.hand_speed_m_s);
    h.offset_W += v_W * dt_s;
  }
  if (e_S.norm() > config_.settle_m || !engaged) {
    h.settled_s = -1.0;
    return false;
  }
  if (h.settled_s < 0.0) h.settled_s = t_s;
  return t_s - h.settled_s >= config_.settle_s;
}

void PracticeOperator::point_wrist(int hand, Hand& h,
                                   const std::array<double, 2>& console_wrist_rad,
                                   double dt_s) noexcept {
  // The wrist angles that point the jaws straight down (−z of S) on the current shaft.
  const sim::Pose X_SE = world_.X_SF(hand) * world_.truth(hand).X_FE;
  const core::Vec3 d = X_SE.linear().transpose() * core::Vec3(0.0, 0.0, -1.0);
  const double yaw = std::asin(std::clamp(d.x(), -1.0, 1.0));
  const double pitch = std::atan2(-d.y(), d.z());
  // The console wrist angles the adapter's map turns into them (q7, q8).
  const follower::InstrumentWristMap& m = wrist_map_;
  const double q_p = (pitch - m.pitch_offset_rad) / m.pitch_sign;
  const double q_y = (yaw - m.yaw_offset_rad) / m.yaw_sign;
  const std::array<double, 2> want =
      m.pitch_from == 0 ? std::array<double, 2>{q_p, q_y} : std::array<double, 2>{q_y, q_p};
  // A handle roll about T's x turns q7 the other way (q7's axis is −x of T at the wrist's zero);
  // a yaw about T's y turns q8 with it (measured on the simulated console).
  static constexpr std::array<double, 2> kTwistToWrist{-1.0, 1.0};
  const double step = config_.wrist_rate_rad_s * dt_s;
  for (std::size_t k = 0; k < 2; ++k) {
    const double rate =
        kTwistToWrist[k] * config_.wrist_gain_per_s * (want[k] - console_wrist_rad[k]);
    // Bounded like a person's wrist (and the page's twist): an angle past the console wrist's
    // range is not wound up.
    h.twist[k] =
        std::clamp(h.twist[k] + std::clamp(rate * dt_s, -step, step), -kMaxTwistRad, kMaxTwistRad);
  }
}

void PracticeOperator::step_pick_place(Hand& h, double t_s) noexcept {
  const double open = 0.0, closed = config_.lever_closed_deg;
  const double phase_t = t_s - h.phase_s;
  const bool settled = h.settled_s >= 0.0 && t_s - h.settled_s >= config_.settle_s;
  const sim::PieceTruth piece = world_.piece(h.piece);
  const int held = world_.instrument_truth(0).held_piece;
  const double half = world_.config().practice.objects.half_size_m;
  const auto& target = world_.config().practice.objects.target_center_m;
  const double carry_z = board_top_m_ + half + config_.grip_above_m + config_.lift_m;
  auto retry = [&] {
    if (h.attempts_on_piece >= config_.max_attempts) {
      h.truth.failed = true;
      enter(h, Phase::kDone, t_s);
    } else {
      enter(h, Phase::kApproach, t_s);
    }
  };
  switch (h.phase) {
    case Phase::kApproach:
      h.lever_deg = open;
      h.goal_S = piece.p_S + core::Vec3(0.0, 0.0, config_.hover_m);
      if (settled) enter(h, Phase::kDescend, t_s);
      break;
    case Phase::kDescend:
      h.goal_S = piece.p_S + core::Vec3(0.0, 0.0, config_.grip_above_m);
      if (settled) {
        ++h.attempts_on_piece;
        ++h.truth.attempts;
        enter(h, Phase::kClose, t_s);
      }
      break;
    case Phase::kClose:
      h.lever_deg = closed;
      if (phase_t >= config_.jaw_wait_s) {
        h.goal_S += core::Vec3(0.0, 0.0, config_.lift_m);
        enter(h, Phase::kLift, t_s);
      }
      break;
    case Phase::kLift:
      if (settled) {
        if (held == h.piece) {
          enter(h, Phase::kCarry, t_s);
        } else {
          retry();
        }
      }
      break;
    case Phase::kCarry: {
      // Side by side in the zone, 10 mm apart along x.
      const double spread = 0.010 * (h.piece - 0.5 * (config_.pieces - 1));
      h.goal_S = core::Vec3(target[0] + spread, target[1], carry_z);
      if (held != h.piece) {
        retry();  // dropped on the way
      } else if (settled) {
        h.goal_S.z() = board_top_m_ + half + config_.grip_above_m + 0.001;
        enter(h, Phase::kLower, t_s);
      }
      break;
    }
    case Phase::kLower:
      // The piece meets the board before the grip point reaches its goal: a short wait will do.
      if (settled || phase_t >= 2.5) enter(h, Phase::kRelease, t_s);
      break;
    case Phase::kRelease:
      h.lever_deg = open;
      if (phase_t >= config_.jaw_wait_s) {
        h.goal_S += core::Vec3(0.0, 0.0, config_.hover_m);
        enter(h, Phase::kRise, t_s);
      }
      break;
    case Phase::kRise:
      if (settled) {
        if (piece.in_target) ++h.truth.placed;
        if (piece.in_target || h.attempts_on_piece >= config_.max_attempts) {
          if (!piece.in_target) h.truth.failed = true;
          ++h.piece;
          h.attempts_on_piece = 0;
        }
        if (h.piece >= config_.pieces) {
          enter(h, Phase::kDone, t_s);
        } else {
          enter(h, Phase::kApproach, t_s);
        }
      }
      break;
    default:
      break;
  }
  h.truth.piece = h.phase == Phase::kDone ? -1 : h.piece;
}

void PracticeOperator::step_retraction(Hand& h, double t_s, double dt_s) noexcept {
  const sim::PracticeTissueConfig& tc = world_.config().practice.tissue;
  const double phase_t = t_s - h.phase_s;
  const bool settled = h.settled_s >= 0.0 && t_s - h.settled_s >= config_.settle_s;
  h.lever_deg = config_.lever_closed_deg;  // jaws closed: pressing with the closed tips
  switch (h.phase) {
    case Phase::kApproach:
      h.goal_S = retraction_top_S_ + core::Vec3(0.0, 0.0, config_.hover_m);
      if (settled) {
        h.press_m = -0.002;  // from 2 mm above the surface
        enter(h, Phase::kPress, t_s);
      }
      break;
    case Phase::kPress: {
      const double force = world_.instrument_truth(1).tissue_force_n;
      // Deeper only once the tips have caught up with the goal (the follower lags ≈ 230 ms) and
      // while the force is below the operator's limit; above it, ease off.
      const core::Vec3 tips = point_S(1);
      const bool caught_up = (h.goal_S - tips).norm() < 0.5e-3;
      if (world_.tissue().max_displacement_m >= tc.retraction_m) {
        h.press_m = retraction_top_S_.z() - tips.z();  // stay where the tips are
        enter(h, Phase::kHold, t_s);
      } else if (force > config_.force_fraction * tc.force_threshold_n) {
        h.press_m -= config_.press_speed_m_s * dt_s;
      } else if (caught_up) {
        // Half as fast once the tissue pushes back (its stiffness grows with the depth).
        h.press_m += (force > 0.5 ? 0.5 : 1.0) * config_.press_speed_m_s * dt_s;
      }
      h.goal_S = retraction_top_S_ - core::Vec3(0.0, 0.0, h.press_m);
      if (phase_t > 4.0 * config_.move_timeout_s) {
        h.truth.failed = true;
        enter(h, Phase::kRise, t_s);
      }
      break;
    }
    case Phase::kHold:
      // Held where it is, easing off should the force creep above the operator's limit.
      if (world_.instrument_truth(1).tissue_force_n >
          config_.force_fraction * tc.force_threshold_n) {
        h.press_m -= config_.press_speed_m_s * dt_s;
        h.goal_S = retraction_top_S_ - core::Vec3(0.0, 0.0, h.press_m);
      }
      if (phase_t >= config_.hold_s) {
        h.goal_S = retraction_top_S_ + core::Vec3(0.0, 0.0, config_.hover_m);
        enter(h, Phase::kRise, t_s);
      }
      break;
    case Phase::kRise:
      if (settled) enter(h, Phase::kDone, t_s);
      break;
    default:
      break;
  }
}

void PracticeOperator::update(double t_s, double dt_s, const std::array<bool, 2>& engaged,
                              const std::array<std::array<double, 2>, 2>& console_wrist_rad,
                              std::array<sim::HandsOnInput, 2>& out) noexcept {
  for (int hand = 0; hand < 2; ++hand) {
    const auto a = static_cast<std::size_t>(hand);
    Hand& h = hands_[a];
    const bool pedal_time = t_s >= config_.start_s;
    if (h.phase == Phase::kWait) {
      h.lever_deg = hand == 0 ? 0.0 : config_.lever_closed_deg;
      h.goal_S = point_S(hand);
      if (engaged[a]) enter(h, Phase::kApproach, t_s);
    }
    // Clutch: pedal up when the hand has gone too far, back towards the start, pedal down.
    if (!h.clutching && engaged[a] && h.offset_W.norm() > config_.reach_m) {
      h.clutching = true;
      ++h.truth.clutches;
    }
    bool pedal = pedal_time;
    if (h.clutching) {
      const bool back = h.offset_W.norm() <= config_.recentre_to_m;
      if (!back) {
        pedal = false;
        if (!engaged[a]) {  // released: the follower holds while the hand comes back
          h.offset_W -= clamp_norm(h.offset_W, config_.hand_speed_m_s * dt_s);
        }
      } else if (engaged[a]) {
        h.clutching = false;  // engaged again (the adapter re-anchored)
      }
    }
    if (h.phase != Phase::kWait && h.phase != Phase::kDone) {
      // Time spent clutching does not count against a move.
      if (h.clutching) h.phase_s += dt_s;
      const bool was_settled = h.settled_s >= 0.0;
      (void)track(hand, h, t_s, dt_s, engaged[a]);
      if (hand == 0) {
        step_pick_place(h, t_s);
      } else {
        step_retraction(h, t_s, dt_s);
      }
      const bool moving = h.phase != Phase::kClose && h.phase != Phase::kRelease &&
                          h.phase != Phase::kHold && h.phase != Phase::kPress &&
                          h.phase != Phase::kLower && h.phase != Phase::kDone;
      if (moving && !was_settled && t_s - h.phase_s > config_.move_timeout_s) {
        h.truth.failed = true;
        enter(h, Phase::kDone, t_s);
      }
    }
    point_wrist(hand, h, console_wrist_rad[a], dt_s);
    sim::HandsOnInput& in = out[a];
    in.offset_W_m = h.offset_W;
    in.roll_rad = h.twist[0];
    in.yaw_rad = h.twist[1];
    in.pedal = pedal ? 1 : 0;
    in.lever_deg = h.lever_deg;
  }
}

}  // namespace openmaster::session
