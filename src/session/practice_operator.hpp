#pragma once
// The practice scenario's scripted operator (`sim --scenario practice`): a person at the simulated
// console who watches the practice scene (its ground truth, as the endoscope shows it) and does two
// tasks by moving the handles, the grasp levers and the pedals — never by touching the follower:
//
//   right hand  pick-and-place: for each of the first `pieces` pieces, open the jaws and point them
//               down, hover over the piece, descend, close, lift, carry to the target zone, lower,
//               open (release), rise. A piece that is not in the jaws after the lift is tried
//               again (up to max_attempts per piece).
//   left hand   retraction: jaws closed and pointing down, hover over the sac's top element, press
//               it down until the sac is displaced by practice.tissue.retraction_m (never pushing
//               on while the tissue force is above force_fraction of the threshold), hold, rise.
//
// Each tick the operator maps the instrument's error in S into a hand motion in W through what a
// person learns of the console: the adapter's alignment A = R_FW and scale s (Δp_W =
// Aᵀ·R_SFᵀ·e_S/s), integrated at a bounded hand speed (the loop closes through the follower's ≈ 230
// ms response, so the gain stays low). Wrist: the console wrist angles that the adapter's
// instrument-wrist map turns into the jaw direction wanted, reached by twisting the handle (closed
// on the console's measured wrist angles). When the hand has moved reach_m from where it started,
// the operator clutches: pedal up, hand back towards the start, pedal down (the adapter
// re-anchors).
//
// update() runs on the console's 200 Hz tick and allocates nothing. Deterministic.

#include <array>
#include <cstdint>

#include "follower/follower_config.hpp"
#include "link/messages.hpp"
#include "sim/follower_world.hpp"
#include "sim/operator_model.hpp"

namespace openmaster::session {

struct PracticeOperatorConfig {
  int pieces = 1;                   // pieces the right hand places (from piece 0)
  int max_attempts = 3;             // grasp attempts per piece
  double start_s = 0.3;             // s, the pedals go down
  double gain_per_s = 2.0;          // 1/s, tip error → hand velocity
  double hand_speed_m_s = 0.09;     // m/s, hand speed limit (≈ 3 cm/s at the tip at s = 1/3)
  double reach_m = 0.15;            // m, hand travel from its start before the operator clutches
  double recentre_to_m = 0.02;      // m, clutching brings the hand back to this far from its start
  double settle_m = 0.0015;         // m, a move is done within this of its goal …
  double settle_s = 0.3;            // s, … held this long
  double move_timeout_s = 12.0;     // s, a move that never settles is given up (the task fails)
  double hover_m = 0.02;            // m, grip point above a piece before descending
  double grip_above_m = 0.006;      // m, grip point above the piece's centre when closing
  double lift_m = 0.03;             // m, lift and carry height above the grasp
  double jaw_wait_s = 0.8;          // s, after a lever change
  double press_speed_m_s = 0.0015;  // m/s, tip speed while pressing the tissue
  double force_fraction = 0.6;      // of practice.tissue.force_threshold_n: stop pressing above
  double hold_s = 1.0;              // s, the retraction is held
  double wrist_gain_per_s = 4.0;    // 1/s, console wrist error → handle twist rate
  double wrist_rate_rad_s = 1.5;    // rad/s, handle twist rate limit
  // deg, the lever fully closed: not a key, the session sets it to operator.lever_travel_deg.
  double lever_closed_deg = 19.53;
  template <class V>
  void visit(V& v) {
    v("pieces", pieces);
    v("max_attempts", max_attempts);
    v("start_s", start_s);
    v("gain_per_s", gain_per_s);
    v("hand_speed_m_s", hand_speed_m_s);
    v("reach_m", reach_m);
    v("recentre_to_m", recentre_to_m);
    v("settle_m", settle_m);
    v("settle_s", settle_s);
    v("move_timeout_s", move_timeout_s);
    v("hover_m", hover_m);
    v("grip_above_m", grip_above_m);
    v("lift_m", lift_m);
    v("jaw_wait_s", jaw_wait_s);
    v("press_speed_m_s", press_speed_m_s);
    v("force_fraction", force_fraction);
    v("hold_s", hold_s);
    v("wrist_gain_per_s", wrist_gain_per_s);
    v("wrist_rate_rad_s", wrist_rate_rad_s);
  }
};

// Throws core::ConfigError-like std::invalid_argument naming the key (prefix) on a bad value.
void validate(const PracticeOperatorConfig& c, const char* prefix);

// What the operator did, per hand (ground truth for tests; the recording's task metrics are
// computed from the recorded channels, not from this).
struct PracticeOperatorTruth {
  const char* phase = "wait";
  int piece = -1;        // the piece being handled (right hand)
  int attempts = 0;      // grasp closures so far
  int placed = 0;        // pieces released in the target zone
  int clutches = 0;      // clutch cycles
  bool done = false;     // every task of this hand finished
  bool failed = false;   // gave up (attempts or a move timed out)
  double done_s = -1.0;  // operator time the hand's tasks were finished, s
};

class PracticeOperator {
 public:
  // `world`: the practice scene (throws std::invalid_argument if it is not one); `follower`: the
  // follower side's configuration (alignment, adapter scale and wrist map) as the operator knows
  // it.
  PracticeOperator(const sim::FollowerWorld& world, const follower::FollowerConfig& follower,
                   const PracticeOperatorConfig& config);

  // One console tick: t_s = operator time (0 at the session's start); `engaged`: the adapter of
  // each hand follows; `console_wrist_rad`: the console's measured wrist angles (q7, q8) per hand.
  // Writes the hands' input into `out`. No allocation.
  void update(double t_s, double dt_s, const std::array<bool, 2>& engaged,
              const std::array<std::array<double, 2>, 2>& console_wrist_rad,
              std::array<sim::HandsOnInput, 2>& out) noexcept;

  [[nodiscard]] const PracticeOperatorTruth& truth(int hand) const {
    return hands_[static_cast<std::size_t>(hand)].truth;
  }

 private:
  enum class Phase : uint8_t {
    kWait,
    kApproach,
    kDescend,
    kClose,
    kLift,
    kCarry,
    kLower,
    kRelease,
    kRise,
    kPress,
    kHold,
    kDone,
  };
  struct Hand {
    Phase phase = Phase::kWait;
    double phase_s = 0.0;     // operator time the phase began, s
    double settled_s = -1.0;  // since when the move is within settle_m (< 0: not)
    bool clutching = false;
    core::Vec3 offset_W = core::Vec3::Zero();  // hand displacement from its start, W, m
    std::array<double, 2> twist{};             // handle roll, yaw, rad
    double lever_deg = 0.0;
    core::Vec3 goal_S = core::Vec3::Zero();  // the controlled point's goal, S, m
    double press_m = 0.0;                    // retraction: how far below the surface, m
    int piece = 0;
    int attempts_on_piece = 0;
    PracticeOperatorTruth truth;
  };
  void enter(Hand& h, Phase p, double t_s) noexcept;
  void step_pick_place(Hand& h, double t_s) noexcept;
  void step_retraction(Hand& h, double t_s, double dt_s) noexcept;
  // The controlled point of a hand in S: the grip point (right) or the jaw tips (left).
  [[nodiscard]] core::Vec3 point_S(int hand) const;
  // Moves the hand towards goal_S; true once settled there for settle_s.
  bool track(int hand, Hand& h, double t_s, double dt_s, bool engaged) noexcept;
  void point_wrist(int hand, Hand& h, const std::array<double, 2>& console_wrist_rad,
                   double dt_s) noexcept;

  const sim::FollowerWorld& world_;
  PracticeOperatorConfig config_;
  follower::InstrumentWristMap wrist_map_;
  std::array<Eigen::Matrix3d, 2> R_FW_;
  std::array<double, 2> scale_{};
  double tip_past_grip_m_ = 0.0;  // jaw tips beyond the grip point, along the jaws, m
  double board_top_m_ = 0.0;
  int retraction_element_ = 0;
  core::Vec3 retraction_top_S_ = core::Vec3::Zero();
  std::array<Hand, 2> hands_{};
};

}  // namespace openmaster::session
