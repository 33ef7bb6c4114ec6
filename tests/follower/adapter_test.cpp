#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numbers>
#include <vector>

#include "core/se3.hpp"
#include "follower/endpoint_adapter.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::follower {
namespace {

using core::Vec3;
using link::AdapterState;
using link::HoldReason;
constexpr int64_t kMs = 1'000'000;
constexpr double kPi = std::numbers::pi;

Vec3 tip_of(const link::ToolTarget& t) { return Vec3(t.tip_F_m[0], t.tip_F_m[1], t.tip_F_m[2]); }

class AdapterTest : public ::testing::Test {
 protected:
  AdapterConfig cfg;
  ArmConfig arm;
  Vec3 tip{0.5545, 0.0, 0.2245};  // measured instrument tip (home pose)
  double roll = 0.1;              // measured instrument roll
  int64_t now = 1'000 * kMs;
  uint32_t seq = 100;
  Vec3 p_m{0.1, 0.2, 0.3};
  core::Quat R_m = core::Quat::Identity();
  double grasp = 0.0;
  std::array<double, 2> wrist{};  // q7, q8
  uint8_t flags = link::master_flags::kAll;

  EndpointAdapter make() {
    EndpointAdapter a(link::Side::kRight, cfg, arm);
    a.set_measured(tip, roll);
    a.enable(now);
    return a;
  }
  link::MasterState sample(uint8_t clutch) const {
    link::MasterState s;
    s.stamp_ns = now - 2 * kMs;
    s.seq = seq;
    s.side = link::Side::kRight;
    s.clutch = clutch;
    s.flags = flags;
    s.position_W_m = {p_m.x(), p_m.y(), p_m.z()};
    s.orientation_W_xyzw = {R_m.x(), R_m.y(), R_m.z(), R_m.w()};
    s.grasp = grasp;
    s.wrist_rad = wrist;
    return s;
  }
  // Advances 5 ms and delivers the next sample.
  AdapterEvent send(EndpointAdapter& a, uint8_t clutch) {
    now += 5 * kMs;
    ++seq;
    a.set_measured(tip, roll);
    return a.on_master_state(sample(clutch), now);
  }
  void engage(EndpointAdapter& a) {
    send(a, 0);
    ASSERT_EQ(send(a, 1), AdapterEvent::kEngaged);
    ASSERT_EQ(a.state(), AdapterState::kEngaged);
  }
  // Moves the master by `delta` in W in steps no longer than 5 mm, one sample each; stops at
  // the first sample that faults.
  void move(EndpointAdapter& a, const Vec3& delta, uint8_t clutch = 1) {
    const int n = std::max(1, static_cast<int>(std::ceil(delta.norm() / 0.005)));
    for (int i = 0; i < n; ++i) {
      p_m += delta / n;
      if (send(a, clutch) == AdapterEvent::kFaulted) return;
    }
  }
  void expect_hold_at_measured(const EndpointAdapter& a, HoldReason why) const {
    EXPECT_EQ(a.state(), AdapterState::kFault);
    EXPECT_EQ(a.reason(), why) << link::hold_reason_name(a.reason());
    EXPECT_TRUE(a.target().hold);
    EXPECT_LT((tip_of(a.target()) - tip).norm(), 1e-12);
    EXPECT_DOUBLE_EQ(a.target().roll_rad, roll);
  }
  // After a fault: engaged samples keep it held (kNeedsReengage), release + engage recovers.
  void expect_needs_reengage(EndpointAdapter& a) {
    send(a, 1);
    EXPECT_EQ(a.state(), AdapterState::kFault);
    EXPECT_EQ(a.reason(), HoldReason::kNeedsReengage);
    EXPECT_TRUE(a.target().hold);
    send(a, 0);
    EXPECT_EQ(a.state(), AdapterState::kReleased);
    send(a, 1);
    EXPECT_EQ(a.state(), AdapterState::kEngaged);
    EXPECT_FALSE(a.target().hold);
  }
};

// ---- The transition table --------------------------------------------------------------------

TEST_F(AdapterTest, UnreachableTargetHoldsWithAReasonUntilReengaged) {
  EndpointAdapter a = make();
  a.set_unreachable(now);  // released: nothing to refuse, stays released
  EXPECT_EQ(a.state(), AdapterState::kReleased);
  engage(a);
  move(a, Vec3(0.01, 0.0, 0.0));
  ASSERT_FALSE(a.target().hold);
  a.set_unreachable(now);
  expect_hold_at_measured(a, HoldReason::kWorkspace);
  expect_needs_reengage(a);
}

TEST_F(AdapterTest, TransitionTable) {
  EndpointAdapter a(link::Side::kRight, cfg, arm);
  a.set_measured(tip, roll);
  struct Row {
    const char* what;
    std::function<void()> event;
    AdapterState state;
    HoldReason reason;
  };
  const std::vector<Row> table = {
      {"initial", [] {}, AdapterState::kDisabled, HoldReason::kDisabled},
      {"sample while disabled is ignored", [&] { send(a, 1); }, AdapterState::kDisabled,
       HoldReason::kDisabled},
      {"enable", [&] { a.enable(now); }, AdapterState::kReleased, HoldReason::kReleased},
      {"engaged without a release first", [&] { send(a, 1); }, AdapterState::kReleased,
       HoldReason::kNeedsReengage},
      {"released sample", [&] { send(a, 0); }, AdapterState::kReleased, HoldReason::kReleased},
      {"clutch engaged", [&] { send(a, 1); }, AdapterState::kEngaged, HoldReason::kNone},
      {"clutch released", [&] { send(a, 0); }, AdapterState::kReleased, HoldReason::kReleased},
      {"stale while released",
       [&] {
         now += 25 * kMs;
         a.tick(now);
       },
       AdapterState::kFault, HoldReason::kStale},
      {"stream back, engaged", [&] { send(a, 1); }, AdapterState::kFault,
       HoldReason::kNeedsReengage},
      {"stream back, released", [&] { send(a, 0); }, AdapterState::kReleased,
       HoldReason::kReleased},
      {"engage", [&] { send(a, 1); }, AdapterState::kEngaged, HoldReason::kNone},
      {"decode error", [&] { a.on_decode_error(now); }, AdapterState::kFault,
       HoldReason::kDecodeError},
      {"released clears", [&] { send(a, 0); }, AdapterState::kReleased, HoldReason::kReleased},
      {"engage", [&] { send(a, 1); }, AdapterState::kEngaged, HoldReason::kNone},
      {"follower fault", [&] { a.set_follower_fault(true, now); }, AdapterState::kFault,
       HoldReason::kFollowerFault},
      {"released sample keeps the fault latched", [&] { send(a, 0); }, AdapterState::kFault,
       HoldReason::kFollowerFault},
      {"stale does not mask it",
       [&] {
         now += 25 * kMs;
         a.tick(now);
       },
       AdapterState::kFault, HoldReason::kFollowerFault},
      {"follower fault cleared", [&] { a.set_follower_fault(false, now); }, AdapterState::kFault,
       HoldReason::kFollowerFault},
      {"released sample", [&] { send(a, 0); }, AdapterState::kReleased, HoldReason::kReleased},
      {"estop", [&] { a.estop(); }, AdapterState::kFault, HoldReason::kEStop},
      {"released sample: estop stays", [&] { send(a, 0); }, AdapterState::kFault,
       HoldReason::kEStop},
      {"enable does nothing outside Disabled", [&] { a.enable(now); }, AdapterState::kFault,
       HoldReason::kEStop},
      {"disable clears estop", [&] { a.disable(); }, AdapterState::kDisabled,
       HoldReason::kDisabled},
      {"enable", [&] { a.enable(now); }, AdapterState::kReleased, HoldReason::kReleased},
      {"released", [&] { send(a, 0); }, AdapterState::kReleased, HoldReason::kReleased},
      {"engage", [&] { send(a, 1); }, AdapterState::kEngaged, HoldReason::kNone},
      {"disable while engaged", [&] { a.disable(); }, AdapterState::kDisabled,
       HoldReason::kDisabled},
  };
  for (const Row& row : table) {
    row.event();
    EXPECT_EQ(a.state(), row.state) << row.what << ": " << link::adapter_state_name(a.state());
    EXPECT_EQ(a.reason(), row.reason) << row.what << ": " << link::hold_reason_name(a.reason());
    EXPECT_EQ(a.target().hold, row.state != AdapterState::kEngaged) << row.what;
  }
}

// ---- Eq. 4 anchoring -------------------------------------------------------------------------

TEST_F(AdapterTest, AnchoringMatchesHandComputedCases) {
  // A: console x → follower y, console y → follower −x (90° about z); s = 1/3.
  arm.alignment_F_W = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  EndpointAdapter a = make();
  engage(a);
  EXPECT_LT((tip_of(a.target()) - tip).norm(), 1e-12);  // p_s = p_s0 at engagement
  move(a, Vec3(0.03, 0.0, 0.006));
  // s·A·Δp = (1/3)·(0, 0.03, 0.006) = (0, 0.01, 0.002).
  EXPECT_LT((tip_of(a.target()) - (tip + Vec3(0.0, 0.01, 0.002))).norm(), 1e-12);
  move(a, Vec3(0.0, -0.015, 0.0));  // Δp total (0.03, −0.015, 0.006) → (0.005, 0.01, 0.002)
  EXPECT_LT((tip_of(a.target()) - (tip + Vec3(0.005, 0.01, 0.002))).norm(), 1e-12);
  EXPECT_EQ(a.target().source_seq, seq);
  EXPECT_EQ(a.target().stamp_ns, now);
  EXPECT_EQ(a.target().source_stamp_ns, now - 2 * kMs);

  // Release, instrument now elsewhere; new scale 0.5; re-engage: new anchors at the new poses.
  send(a, 0);
  tip += Vec3(0.004, -0.002, 0.001);
  ASSERT_TRUE(a.set_scale(0.5));
  send(a, 1);
  EXPECT_LT((tip_of(a.target()) - tip).norm(), 1e-12);
  move(a, Vec3(0.0, 0.0, -0.02));  // 0.5·(0, 0, −0.02)
  EXPECT_LT((tip_of(a.target()) - (tip + Vec3(0.0, 0.0, -0.01))).norm(), 1e-12);
}

TEST_F(AdapterTest, RollComesFromTheTwistAboutTheToolAxisOnly) {
  R_m = core::quat_from_axis_angle(Vec3(0.2, 0.5, 1.0), 0.7);  // arbitrary starting handle pose
  const core::Quat R_m0 = R_m;
  EndpointAdapter a = make();
  engage(a);
  EXPECT_DOUBLE_EQ(a.target().roll_rad, roll);
  // Pure swing (about an axis ⟂ tool z, in the tool frame): no roll.
  R_m = R_m0 * core::quat_from_axis_angle(Vec3(1, 0.3, 0), 0.5);
  send(a, 1);
  EXPECT_NEAR(a.target().roll_rad, roll, 1e-12);
  // Swing then twist: only the twist counts.
  R_m = R_m0 * core::quat_from_axis_angle(Vec3(0, 1, 0), 0.4) *
        core::quat_from_axis_angle(Vec3(0, 0, 1), 0.25);
  send(a, 1);
  EXPECT_NEAR(a.target().roll_rad, roll + 0.25, 1e-9);
  // Continuous twist past ±π stays continuous (unwrapped).
  for (int i = 1; i <= 40; ++i) {
    R_m = R_m0 * core::quat_from_axis_angle(Vec3(0, 0, 1), 0.1 * i);
    send(a, 1);
  }
  EXPECT_NEAR(a.target().roll_rad, roll + 4.0, 1e-9);
  // The position is untouched by rotation.
  EXPECT_LT((tip_of(a.target()) - tip).norm(), 1e-12);
}

TEST_F(AdapterTest, RollSignAndWristDropoutFreezeWithoutJump) {
  cfg.roll_sign = -1.0;
  EndpointAdapter a = make();
  engage(a);
  R_m = core::quat_from_axis_angle(Vec3(0, 0, 1), 0.3);
  send(a, 1);
  EXPECT_NEAR(a.target().roll_rad, roll - 0.3, 1e-12);
  flags = link::master_flags::kAll & ~link::master_flags::kWristOk;
  R_m = core::quat_from_axis_angle(Vec3(0, 0, 1), 0.9);  // untrustworthy while wrist not ok
  send(a, 1);
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  EXPECT_NEAR(a.target().roll_rad, roll - 0.3, 1e-12);
  flags = link::master_flags::kAll;
  send(a, 1);  // wrist back: continues from the frozen roll
  EXPECT_NEAR(a.target().roll_rad, roll - 0.3, 1e-12);
  R_m = core::quat_from_axis_angle(Vec3(0, 0, 1), 1.0);
  send(a, 1);
  EXPECT_NEAR(a.target().roll_rad, roll - 0.4, 1e-12);
}

TEST_F(AdapterTest, ReleasedTargetIsTheMeasuredTip) {
  EndpointAdapter a = make();
  send(a, 0);
  for (int i = 0; i < 10; ++i) {
    tip += Vec3(0.001, -0.0005, 0.0002);
    roll += 0.01;
    move(a, Vec3(0.004, 0.0, 0.0), 0);
    EXPECT_TRUE(a.target().hold);
    EXPECT_EQ(a.reason(), HoldReason::kReleased);
    EXPECT_LT((tip_of(a.target()) - tip).norm(), 1e-15);
    EXPECT_DOUBLE_EQ(a.target().roll_rad, roll);
  }
  // Also between samples: set_measured alone updates the held target.
  tip += Vec3(0.0, 0.0, 0.003);
  a.set_measured(tip, roll);
  EXPECT_LT((tip_of(a.target()) - tip).norm(), 1e-15);
}

TEST_F(AdapterTest, NoTargetJumpAtReengagement) {
  EndpointAdapter a = make();
  engage(a);
  move(a, Vec3(0.02, 0.01, -0.01));
  tip = tip_of(a.target());  // a still instrument that reached its target
  send(a, 0);
  const Vec3 released = tip_of(a.target());
  move(a, Vec3(-0.12, 0.05, 0.04), 0);  // 13.5 cm of master repositioning while released
  EXPECT_LT((tip_of(a.target()) - released).norm(), 1e-6);
  send(a, 1);
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  EXPECT_LT((tip_of(a.target()) - released).norm(), 1e-6);  // discontinuity < 1 µm
  EXPECT_NEAR(a.target().roll_rad, roll, 1e-12);
}

// ---- Validity rules --------------------------------------------------------------------------

TEST_F(AdapterTest, StaleStreamHolds) {
  EndpointAdapter a = make();
  engage(a);
  EXPECT_EQ(a.tick(now + 17 * kMs), AdapterEvent::kNone);
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  now += 19 * kMs;
  EXPECT_EQ(a.tick(now), AdapterEvent::kFaulted);
  expect_hold_at_measured(a, HoldReason::kStale);
  expect_needs_reengage(a);
}

TEST_F(AdapterTest, NeverReceivedStreamGoesStale) {
  EndpointAdapter a = make();
  a.tick(now + 21 * kMs);
  EXPECT_EQ(a.state(), AdapterState::kFault);
  EXPECT_EQ(a.reason(), HoldReason::kStale);
}

TEST_F(AdapterTest, SequenceGapHolds) {
  EndpointAdapter a = make();
  engage(a);
  seq += cfg.max_lost_samples;  // exactly max_lost_samples lost: still fine
  send(a, 1);
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  EXPECT_EQ(a.lost_samples(), static_cast<uint32_t>(cfg.max_lost_samples));
  seq += cfg.max_lost_samples + 1;
  p_m += Vec3(0.003, 0, 0);
  EXPECT_EQ(send(a, 1), AdapterEvent::kFaulted);
  expect_hold_at_measured(a, HoldReason::kSequenceGap);
  expect_needs_reengage(a);
}

TEST_F(AdapterTest, ReorderedAndDuplicateSamplesAreDroppedAndNeverMoveBackwards) {
  EndpointAdapter a = make();
  engage(a);
  std::vector<link::MasterState> history;
  for (int i = 0; i < 6; ++i) {
    p_m += Vec3(0.003, 0.0, 0.0);
    send(a, 1);
    history.push_back(sample(1));
  }
  const link::ToolTarget newest = a.target();
  // Replays of every older sample and a duplicate of the newest: all dropped.
  for (const auto& old : history) {
    now += kMs;
    EXPECT_EQ(a.on_master_state(old, now), AdapterEvent::kDropped);
    EXPECT_EQ(tip_of(a.target()), tip_of(newest));
    EXPECT_EQ(a.target().source_seq, newest.source_seq);
  }
  EXPECT_EQ(a.dropped_samples(), 6U);
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  // The stream continues forward normally.
  p_m += Vec3(0.003, 0.0, 0.0);
  send(a, 1);
  EXPECT_GT(a.target().tip_F_m[0], newest.tip_F_m[0]);
}

TEST_F(AdapterTest, SequenceWrapAroundIsNotAReorder) {
  seq = std::numeric_limits<uint32_t>::max() - 3;
  EndpointAdapter a = make();
  engage(a);
  for (int i = 0; i < 6; ++i) send(a, 1);
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  EXPECT_EQ(a.dropped_samples(), 0U);
}

TEST_F(AdapterTest, NanAndBadQuaternionAndDecodeErrorsHold) {
  {
    EndpointAdapter a = make();
    engage(a);
    now += 5 * kMs;
    link::MasterState s = sample(1);
    s.seq = ++seq;
    s.position_W_m[1] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(a.on_master_state(s, now), AdapterEvent::kFaulted);
    expect_hold_at_measured(a, HoldReason::kDecodeError);
    expect_needs_reengage(a);
  }
  {
    EndpointAdapter a = make();
    engage(a);
    now += 5 * kMs;
    link::MasterState s = sample(1);
    s.seq = ++seq;
    s.orientation_W_xyzw = {0.5, 0.5, 0.5, 0.9};  // not unit
    a.on_master_state(s, now);
    expect_hold_at_measured(a, HoldReason::kDecodeError);
  }
  {
    EndpointAdapter a = make();
    engage(a);
    a.on_decode_error(now);
    expect_hold_at_measured(a, HoldReason::kDecodeError);
    expect_needs_reengage(a);
  }
  {
    EndpointAdapter a = make();
    engage(a);
    now += 5 * kMs;
    link::MasterState s = sample(1);
    s.seq = ++seq;
    s.side = link::Side::kLeft;  // misrouted sample
    a.on_master_state(s, now);
    expect_hold_at_measured(a, HoldReason::kDecodeError);
  }
}

TEST_F(AdapterTest, InvalidFlagsHold) {
  for (const uint8_t cleared : {link::master_flags::kValid, link::master_flags::kArmOk}) {
    flags = link::master_flags::kAll;
    EndpointAdapter a = make();
    engage(a);
    flags = static_cast<uint8_t>(link::master_flags::kAll & ~cleared);
    p_m += Vec3(0.003, 0, 0);
    send(a, 1);
    expect_hold_at_measured(a, HoldReason::kInvalidFlags);
    flags = link::master_flags::kAll;
    expect_needs_reengage(a);
  }
}

TEST_F(AdapterTest, PerSampleJumpHolds) {
  EndpointAdapter a = make();
  engage(a);
  p_m += Vec3(0.0, 0.015, 0.0);  // below the 2 cm limit
  send(a, 1);
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  p_m += Vec3(0.0, 0.021, 0.0);
  EXPECT_EQ(send(a, 1), AdapterEvent::kFaulted);
  expect_hold_at_measured(a, HoldReason::kJump);
  expect_needs_reengage(a);
}

TEST_F(AdapterTest, WorkspaceBoxHolds) {
  arm.workspace_max_F_m = {0.60, 0.25, 0.37};
  EndpointAdapter a = make();
  engage(a);
  move(a, Vec3(0.12, 0.0, 0.0));  // tip x 0.5545 + 0.04 = 0.5945: inside
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  const Vec3 last_good = tip_of(a.target());
  move(a, Vec3(0.03, 0.0, 0.0));  // crosses x = 0.60
  expect_hold_at_measured(a, HoldReason::kWorkspace);
  EXPECT_GT((tip_of(a.target()) - last_good).norm(), 0.03);  // held at the measured tip instead
}

TEST_F(AdapterTest, InsertionDepthHolds) {
  EndpointAdapter a = make();
  engage(a);
  // Withdraw (master up = tip up toward the trocar): depth 0.15 m − Δ/3 falls below 0.03 m.
  move(a, Vec3(0.0, 0.0, 0.33));
  EXPECT_EQ(a.state(), AdapterState::kEngaged);
  move(a, Vec3(0.0, 0.0, 0.04));
  expect_hold_at_measured(a, HoldReason::kInsertionDepth);
  expect_needs_reengage(a);
}

// ---- Scale, jaw, allocation ------------------------------------------------------------------

TEST_F(AdapterTest, ScaleCannotChangeWhileEngaged) {
  EndpointAdapter a = make();
  EXPECT_DOUBLE_EQ(a.scale(), 1.0 / 3.0);
  engage(a);
  EXPECT_FALSE(a.set_scale(0.5));
  EXPECT_DOUBLE_EQ(a.scale(), 1.0 / 3.0);
  move(a, Vec3(0.03, 0, 0));
  EXPECT_LT((tip_of(a.target()) - (tip + Vec3(0.01, 0, 0))).norm(), 1e-12);
  send(a, 0);
  EXPECT_FALSE(a.set_scale(0.0));  // outside [scale_min, scale_max]
  EXPECT_FALSE(a.set_scale(2.0));
  EXPECT_FALSE(a.set_scale(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_TRUE(a.set_scale(0.5));
  EXPECT_DOUBLE_EQ(a.scale(), 0.5);
}

TEST_F(AdapterTest, JawIsRateLimitedAndSlowerRightAfterEngagement) {
  EndpointAdapter a = make();
  grasp = 0.6;
  engage(a);                                // jaw starts at 0 while the operator already holds 0.6
  for (int i = 0; i < 20; ++i) send(a, 1);  // 100 ms
  EXPECT_NEAR(a.target().jaw, cfg.jaw_rate_engage_per_s * 0.105, 1e-9);
  for (int i = 0; i < 300 && std::abs(a.target().jaw - grasp) > 1e-12; ++i) send(a, 1);
  EXPECT_NEAR(a.target().jaw, grasp, 1e-12);  // caught up
  grasp = 0.0;
  send(a, 1);
  EXPECT_NEAR(a.target().jaw, 0.6 - cfg.jaw_rate_per_s * 0.005, 1e-9);  // fast rate now
  for (int i = 0; i < 20; ++i) send(a, 1);
  EXPECT_NEAR(a.target().jaw, 0.0, 1e-12);
  // Grasp stream not ok: the jaw holds its last command.
  flags = link::master_flags::kAll & ~link::master_flags::kGraspOk;
  grasp = 1.0;
  send(a, 1);
  EXPECT_NEAR(a.target().jaw, 0.0, 1e-12);
  // After re-engagement the slow phase starts again.
  flags = link::master_flags::kAll;
  send(a, 0);
  send(a, 1);
  EXPECT_NEAR(a.target().jaw, cfg.jaw_rate_engage_per_s * 0.005, 1e-9);
}

// The articulated instrument's wrist: the master's wrist angles through the configured map
// (which angle, sign, offset), clamped, at the rate limit; held while released or with the wrist
// not ok.
TEST_F(AdapterTest, InstrumentWristFollowsTheMappedMasterWristAtItsRateLimit) {
  cfg.instrument_wrist.pitch_from = 1;  // pitch from q8, yaw from q7
  cfg.instrument_wrist.yaw_sign = -1.0;
  cfg.instrument_wrist.pitch_offset_rad = 0.1;
  cfg.instrument_wrist.yaw_max_rad = 0.5;
  cfg.instrument_wrist.rate_rad_s = 2.0;
  EndpointAdapter a = make();
  wrist = {0.8, 0.3};  // q7, q8
  send(a, 0);          // released: nothing moves
  EXPECT_EQ(a.instrument_wrist_rad()[0], 0.0);
  engage(a);
  const double step = 2.0 * 0.005;
  EXPECT_NEAR(a.instrument_wrist_rad()[0], step, 1e-12);   // towards 0.3 + 0.1
  EXPECT_NEAR(a.instrument_wrist_rad()[1], -step, 1e-12);  // towards −0.8, clamped to −0.5
  for (int i = 0; i < 100; ++i) send(a, 1);
  EXPECT_NEAR(a.instrument_wrist_rad()[0], 0.4, 1e-12);
  EXPECT_NEAR(a.instrument_wrist_rad()[1], -0.5, 1e-12);
  // Wrist not ok: the command holds; released: it holds too.
  flags = link::master_flags::kAll & ~link::master_flags::kWristOk;
  wrist = {0.0, 0.0};
  send(a, 1);
  EXPECT_NEAR(a.instrument_wrist_rad()[0], 0.4, 1e-12);
  flags = link::master_flags::kAll;
  send(a, 0);
  send(a, 0);
  EXPECT_NEAR(a.instrument_wrist_rad()[0], 0.4, 1e-12);
  // Re-engaged with the wrist at 0: back towards the offset at the rate limit.
  send(a, 1);
  EXPECT_NEAR(a.instrument_wrist_rad()[0], 0.4 - step, 1e-12);
}

TEST_F(AdapterTest, ReportFillsTheFollowerState) {
  EndpointAdapter a = make();
  engage(a);
  move(a, Vec3(0.003, 0, 0));
  link::FollowerState st;
  a.report(st);
  EXPECT_EQ(st.state, AdapterState::kEngaged);
  EXPECT_EQ(st.reason, HoldReason::kNone);
  EXPECT_EQ(st.last_master_seq, seq);
  EXPECT_EQ(st.target_F_m, a.target().tip_F_m);
  EXPECT_EQ(st.tip_F_m[0], tip.x());
}

TEST_F(AdapterTest, EventsAllocateNothing) {
  EndpointAdapter a = make();
  engage(a);
  test::AllocGuard guard;
  for (int i = 0; i < 50; ++i) {
    p_m += Vec3(0.001, 0.0005, 0.0);
    R_m = core::quat_from_axis_angle(Vec3(0.1, 0.0, 1.0), 0.01 * i);
    send(a, 1);
    a.tick(now + kMs);
  }
  send(a, 0);
  a.tick(now + 30 * kMs);
  EXPECT_EQ(guard.allocations(), 0);
}

// A second master-state source (link::SourceGate via FollowerSide): the hand holds with
// kSecondSource from any enabled state while it is set — the bound stream's samples, a stale
// window or a malformed sample leave the reason as it is — and once cleared it recovers as from
// a fault: released first, then engaged, anchored at the held tip.
TEST_F(AdapterTest, SecondSourceHoldsUntilClearedThenNeedsARelease) {
  EndpointAdapter a = make();
  engage(a);
  a.set_second_source(true, now);
  expect_hold_at_measured(a, HoldReason::kSecondSource);
  move(a, Vec3(0.01, 0.0, 0.0));  // the bound console moves on: nothing follows
  send(a, 0);                     // and releases: still held
  expect_hold_at_measured(a, HoldReason::kSecondSource);
  EXPECT_EQ(a.on_decode_error(now), AdapterEvent::kNone);
  now += 40 * kMs;
  a.tick(now);
  expect_hold_at_measured(a, HoldReason::kSecondSource);
  a.set_second_source(false, now);
  EXPECT_EQ(a.reason(), HoldReason::kSecondSource);  // cleared, still held until released
  expect_needs_reengage(a);
  // From Released too (a second source forbids engaging), and e-stop keeps its own reason.
  send(a, 0);
  a.set_second_source(true, now);
  expect_hold_at_measured(a, HoldReason::kSecondSource);
  a.estop();
  a.set_second_source(true, now);
  EXPECT_EQ(a.reason(), HoldReason::kEStop);
  // disable() clears it.
  a.disable();
  EXPECT_FALSE(a.second_source());
  a.enable(now);
  EXPECT_EQ(a.state(), AdapterState::kReleased);
}

}  // namespace
}  // namespace openmaster::follower
