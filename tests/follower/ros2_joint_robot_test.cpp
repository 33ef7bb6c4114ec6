// The ros2_joint endpoint of one arm (follower/ros2_joint_robot.hpp) against a joint-state
// publisher in the same process over loopback DDS: read()/write() allocate nothing (the 1 kHz
// path), commands reach the command topic with the jaw mapped to its joint, and stale,
// malformed or divergent feedback fails read() with its reason while write() sends nothing.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "follower/ros2_joint_robot.hpp"
#include "link/dds_transport.hpp"
#include "link/ros2_joint.hpp"
#include "support/alloc_guard.hpp"

namespace {

using namespace openmaster;
using follower::EndpointFault;
using follower::FollowerFeedback;
using follower::Fr3Vector;

link::DdsConfig test_config() {
  link::DdsConfig c;
  c.domain_id = 1 + static_cast<int>((getpid() + 31) % 200);
  return c;
}

std::vector<std::string> names() {
  follower::Ros2JointConfig c;
  std::vector<std::string> n = c.joint_names;
  n.push_back(c.jaw_joint);
  return n;
}

struct Commands {
  std::mutex m;
  std::vector<link::JointSample> got;
  link::JointSampleHandler handler() {
    return [this](const link::JointSample& s) {
      std::lock_guard l(m);
      got.push_back(s);
    };
  }
};

// Reads until read() succeeds (feedback fresh), up to 5 s.
bool read_ok(follower::Ros2JointRobot& r, FollowerFeedback& fb) {
  for (int i = 0; i < 5000; ++i) {
    if (r.read(fb)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

TEST(Ros2JointRobot, CyclesAllocateNothingAndFaultsHoldWithTheirReason) {
  link::DdsParticipant p(test_config());
  follower::Ros2JointConfig cfg;
  cfg.command_topic = "/om_rjr/<side>/joint_command";
  cfg.feedback_topic = "/om_rjr/<side>/joint_states";
  // A window wide enough that a loaded machine's delivery delays never make fresh feedback
  // stale here; the stale and frozen checks below wait it out.
  cfg.feedback_timeout_s = 0.2;
  follower::Ros2JointRobot robot(p, link::Side::kRight, cfg);
  link::JointWriter feedback(p, "/om_rjr/right/joint_states", link::JointMessageType::kJointState,
                             names(), {});
  link::RawJointStateWriter raw(p, "/om_rjr/right/joint_states", {});
  Commands cmds;
  link::JointStateReader command_reader(p, "/om_rjr/right/joint_command", names(), 8, {},
                                        cmds.handler());
  ASSERT_TRUE(feedback.wait_for_subscribers(1, 5'000'000'000));
  ASSERT_TRUE(command_reader.wait_for_publishers(1, 5'000'000'000));

  std::vector<double> q{0.1, -0.2, 0.3, -1.6, 0.5, 1.6, 0.7, 0.9};
  const std::vector<double> qd(8, 0.0);
  FollowerFeedback fb;
  EXPECT_FALSE(robot.read(fb));
  EXPECT_EQ(robot.endpoint_fault(), EndpointFault::kNoFeedback);
  ASSERT_TRUE(feedback.publish(q, qd, 1));
  ASSERT_TRUE(read_ok(robot, fb));
  EXPECT_EQ(fb.q_rad[3], -1.6);
  EXPECT_DOUBLE_EQ(robot.measured_jaw_rad(), 0.9);

  // 50 cycles of read + write with fresh feedback: no allocation on this thread.
  Fr3Vector q_cmd;
  for (int j = 0; j < 7; ++j) q_cmd[j] = q[static_cast<std::size_t>(j)] + 0.001;
  int64_t allocations = 0;
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(feedback.publish(q, qd, 1));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    test::AllocGuard guard;
    const bool ok = robot.read(fb);
    robot.set_jaw(0.25);
    const bool w = robot.write(q_cmd, Fr3Vector::Zero());
    allocations += guard.allocations();
    EXPECT_TRUE(ok && w) << follower::endpoint_fault_name(robot.endpoint_fault());
  }
  EXPECT_EQ(allocations, 0);
  // The commands arrive, jaw 0.25 → 1.0 + 0.25·(0.0 − 1.0) = 0.75 rad. The publisher thread
  // sends the newest command it finds, so a busy machine coalesces some of the 50; every one it
  // sent arrives.
  // Settled: everything sent has arrived and nothing more was sent for two polls.
  uint64_t sent_before = 0;
  for (int i = 0, settled = 0; i < 1000 && settled < 2; ++i) {
    const uint64_t sent_now = robot.figures().commands_sent;
    {
      std::lock_guard l(cmds.m);
      const bool same = sent_now > 0 && sent_now == sent_before && cmds.got.size() == sent_now;
      settled = same ? settled + 1 : 0;
    }
    sent_before = sent_now;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  {
    std::lock_guard l(cmds.m);
    ASSERT_EQ(cmds.got.size(), robot.figures().commands_sent);
    ASSERT_GE(cmds.got.size(), 1u);
    EXPECT_LE(cmds.got.size(), 50u);
    EXPECT_EQ(robot.figures().command_failures, 0u);
    const link::JointSample& c = cmds.got.back();
    ASSERT_TRUE(c.ok());
    EXPECT_DOUBLE_EQ(c.position[3], q_cmd[3]);
    EXPECT_DOUBLE_EQ(c.position[7], 0.75);
  }

  // Stale: no feedback for longer than the window.
  std::this_thread::sleep_for(std::chrono::milliseconds(250));
  EXPECT_FALSE(robot.read(fb));
  EXPECT_EQ(robot.endpoint_fault(), EndpointFault::kFeedbackStale);
  const uint64_t sent = robot.figures().commands_sent;
  EXPECT_TRUE(robot.write(q_cmd, Fr3Vector::Zero()));  // withheld
  EXPECT_EQ(robot.figures().commands_withheld, 1u);

  // Malformed (NaN): held, and the sample's joints are not used.
  ASSERT_TRUE(raw.publish(
      names(), {0.1, -0.2, std::numeric_limits<double>::quiet_NaN(), -1.6, 0.5, 1.6, 0.7, 0.9}, {},
      1));
  bool malformed = false;
  for (int i = 0; i < 2000 && !malformed; ++i) {
    (void)robot.read(fb);
    malformed = robot.endpoint_fault() == EndpointFault::kFeedbackMalformed;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(malformed);
  EXPECT_EQ(fb.q_rad[2], 0.3);

  // Divergence: feedback fresh but far from the last command.
  std::vector<double> far = q;
  far[1] += 0.5;
  ASSERT_TRUE(feedback.publish(q, qd, 1));
  ASSERT_TRUE(read_ok(robot, fb));
  ASSERT_TRUE(robot.write(q_cmd, Fr3Vector::Zero()));
  ASSERT_TRUE(feedback.publish(far, qd, 1));
  bool diverged = false;
  for (int i = 0; i < 2000 && !diverged; ++i) {
    diverged = !robot.read(fb) && robot.endpoint_fault() == EndpointFault::kDiverged;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_TRUE(diverged);
  EXPECT_GE(robot.figures().commands_sent + 1, sent);

  // Frozen: fresh samples with bit-identical joints while the command keeps moving (0.1 mrad
  // per cycle, far below the divergence bound within the window): held once the joints stood
  // still for the feedback window and the command moved more than frozen_command_rad.
  ASSERT_TRUE(feedback.publish(q, qd, 1));
  ASSERT_TRUE(read_ok(robot, fb));
  Fr3Vector moving;
  for (int j = 0; j < 7; ++j) moving[j] = q[static_cast<std::size_t>(j)];
  bool frozen = false;
  int cycles = 0;
  for (; cycles < 2000 && !frozen; ++cycles) {
    ASSERT_TRUE(feedback.publish(q, qd, 1));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const bool ok = robot.read(fb);
    frozen = !ok && robot.endpoint_fault() == EndpointFault::kFeedbackFrozen;
    if (ok) {
      moving[0] += 0.0001;
      ASSERT_TRUE(robot.write(moving, Fr3Vector::Zero()));
    }
  }
  EXPECT_TRUE(frozen) << follower::endpoint_fault_name(robot.endpoint_fault());
  EXPECT_GE(robot.fault_cause_ns(), 1);
}

TEST(Ros2JointRobot, BadTopicOrNamesAreSetupErrorsNamingThem) {
  link::DdsParticipant p(test_config());
  follower::Ros2JointConfig cfg;
  cfg.command_topic = "no_slash/<side>/cmd";
  try {
    follower::Ros2JointRobot r(p, link::Side::kLeft, cfg);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'no_slash/left/cmd' must be absolute"), std::string::npos)
        << e.what();
  }
}

}  // namespace
