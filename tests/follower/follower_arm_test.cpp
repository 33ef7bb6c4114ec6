#include <gtest/gtest.h>

#include "follower/follower_arm.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::follower {
namespace {

// A kinematic robot: the measured joints are the last command.
class KinematicRobot final : public FollowerRobot {
 public:
  Fr3Vector q = to_vector(ArmConfig{}.q_home_rad);
  bool fault = false;
  bool fail_read = false;
  int writes = 0;
  bool read(FollowerFeedback& out) noexcept override {
    if (fail_read) return false;
    out.q_rad = q;
    out.fault = fault;
    return true;
  }
  bool write(const Fr3Vector& q_cmd, const Fr3Vector&) noexcept override {
    q = q_cmd;
    ++writes;
    return true;
  }
};

link::MasterState sample(uint32_t seq, uint8_t clutch, double x) {
  link::MasterState s;
  s.seq = seq;
  s.clutch = clutch;
  s.flags = link::master_flags::kAll;
  s.position_W_m = {x, 0.0, 0.0};
  return s;
}

TEST(FollowerArm, FollowsWhileEngagedAndHoldsOnRobotFault) {
  const FollowerConfig cfg;
  KinematicRobot robot;
  FollowerArm arm(link::Side::kRight, cfg, robot);
  ASSERT_TRUE(arm.start(0));
  const double x0 = arm.state().tip_F_m[0];
  uint32_t seq = 0;
  double x = 0.0;
  int64_t now = 0;
  for (int k = 0; k < 3000; ++k) {
    now = static_cast<int64_t>(k) * 1'000'000;
    if (k % 5 == 0) {
      if (k > 100 && x < 0.03) x += 0.0002;
      arm.on_master_state(sample(++seq, k < 50 ? 0 : 1, x), now);
    }
    ASSERT_TRUE(arm.step(now));
  }
  EXPECT_EQ(arm.state().state, link::AdapterState::kEngaged);
  EXPECT_NEAR(arm.state().tip_F_m[0] - x0, 0.01, 0.5e-3);  // 3 cm / 3, settled
  EXPECT_LT(arm.state().rcm_deviation_m, 0.1e-3);
  EXPECT_EQ(robot.writes, 3000);

  // The robot reports a fault: the adapter holds; after it clears a re-engagement is needed.
  robot.fault = true;
  now += 1'000'000;
  EXPECT_TRUE(arm.step(now));
  EXPECT_EQ(arm.state().state, link::AdapterState::kFault);
  EXPECT_EQ(arm.state().reason, link::HoldReason::kFollowerFault);
  robot.fault = false;
  now += 1'000'000;
  arm.step(now);  // fault cleared, still held until the operator re-engages
  EXPECT_EQ(arm.state().state, link::AdapterState::kFault);
  now += 4'000'000;
  arm.on_master_state(sample(++seq, 1, x), now);
  arm.step(now);
  EXPECT_EQ(arm.state().reason, link::HoldReason::kNeedsReengage);
  arm.on_master_state(sample(++seq, 0, x), now + 5'000'000);
  arm.step(now + 5'000'000);
  EXPECT_EQ(arm.state().state, link::AdapterState::kReleased);

  // A read failure is a follower fault too.
  robot.fail_read = true;
  EXPECT_FALSE(arm.step(now + 6'000'000));
  EXPECT_EQ(arm.state().reason, link::HoldReason::kFollowerFault);
}

TEST(FollowerArm, StepAllocatesNothing) {
  const FollowerConfig cfg;
  KinematicRobot robot;
  FollowerArm arm(link::Side::kLeft, cfg, robot);
  ASSERT_TRUE(arm.start(0));
  link::MasterState s = sample(1, 0, 0.0);
  s.side = link::Side::kLeft;
  arm.on_master_state(s, 0);
  test::AllocGuard guard;
  for (int k = 1; k < 20; ++k) {
    const int64_t now = static_cast<int64_t>(k) * 1'000'000;
    if (k % 5 == 0) {
      s.seq++;
      s.clutch = 1;
      s.position_W_m[0] += 0.001;
      arm.on_master_state(s, now);
    }
    EXPECT_TRUE(arm.step(now));
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(arm.state().state, link::AdapterState::kEngaged);
}

}  // namespace
}  // namespace openmaster::follower
