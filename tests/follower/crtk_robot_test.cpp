// The crtk endpoint (follower/crtk_robot.hpp): one arm against a CRTK peer in the same process
// over loopback DDS — read_tool()/write_tool() allocate nothing (the 1 kHz path), servo_cp and
// jaw/servo_jp arrive valid (stamp != 0), state_command enables the arm; FAULT, not ready,
// invalid (stamp 0), stale and frozen feedback fail read_tool() with their reason while nothing
// is sent. And FollowerArm with an arm that owns its RCM (a fake tool endpoint): servo poses
// only while engaged, in the port frame, round-tripping to the adapter's target.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <future>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "follower/crtk_robot.hpp"
#include "follower/follower_arm.hpp"
#include "link/crtk_topics.hpp"
#include "link/dds_transport.hpp"
#include "support/alloc_guard.hpp"

namespace {

using namespace openmaster;
using follower::EndpointFault;
using follower::ToolPose;

link::DdsConfig test_config() {
  link::DdsConfig c;
  c.domain_id = 1 + static_cast<int>((getpid() + 57) % 200);
  return c;
}

// The arm's side of the topics.
struct Peer {
  link::PoseWriter measured;
  link::OperatingStateWriter op;
  std::mutex m;
  std::vector<link::CrtkPose> servo;
  std::vector<link::JointSample> jaw;
  std::vector<std::string> commands;
  link::PoseReader servo_reader;
  link::JointStateReader jaw_reader;
  link::StringStampedReader command_reader;
  explicit Peer(link::DdsParticipant& p)
      : measured(p, "/om_crtk/right/measured_cp", "right_rcm", {}),
        op(p, "/om_crtk/right/operating_state", {}),
        servo_reader(p, "/om_crtk/right/servo_cp", {},
                     [this](const link::CrtkPose& s) {
                       std::lock_guard l(m);
                       servo.push_back(s);
                     }),
        jaw_reader(p, "/om_crtk/right/jaw/servo_jp", {"jaw"}, 1, {},
                   [this](const link::JointSample& s) {
                     std::lock_guard l(m);
                     jaw.push_back(s);
                   }),
        command_reader(p, "/om_crtk/right/state_command", {}, [this](const link::CrtkString& s) {
          std::lock_guard l(m);
          commands.emplace_back(s.text.data());
        }) {}
  bool pose(double x, int64_t stamp = 1) {
    link::CrtkPose p;
    p.stamp_ros_ns = stamp;
    p.position_m = {x, 0.01, 0.1};
    return measured.publish(p);
  }
  bool state(link::CrtkState s, bool homed) {
    link::CrtkOperating o;
    o.stamp_ros_ns = 1;
    o.state = s;
    o.is_homed = homed;
    return op.publish(o);
  }
  bool got_command(const std::string& c) {
    std::lock_guard l(m);
    for (const auto& x : commands) {
      if (x == c) return true;
    }
    return false;
  }
};

// Polls read_tool() (publishing `x` each time) until the fault is `want`, up to 5 s.
bool until(follower::CrtkRobot& r, Peer& peer, EndpointFault want, double x, bool publish = true) {
  ToolPose p;
  for (int i = 0; i < 2500; ++i) {
    if (publish) (void)peer.pose(x);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    (void)r.read_tool(p);
    if (r.endpoint_fault() == want) return true;
  }
  return false;
}

TEST(CrtkRobot, CyclesAllocateNothingAndFaultsHoldWithTheirReason) {
  link::DdsParticipant p(test_config());
  follower::CrtkConfig cfg;
  cfg.namespace_right = "/om_crtk/right";
  cfg.namespace_left = "/om_crtk/left";
  // Wide enough that delivery delays on a loaded machine never make fresh feedback stale.
  cfg.feedback_timeout_s = 0.2;
  follower::CrtkRobot robot(p, link::Side::kRight, cfg);
  Peer peer(p);
  ToolPose tp;
  EXPECT_FALSE(robot.read_tool(tp));
  EXPECT_EQ(robot.endpoint_fault(), EndpointFault::kNoFeedback);

  // Setup: the robot sends "enable" until the arm reports ENABLED and homed.
  auto ready =
      std::async(std::launch::async, [&] { return robot.wait_until_ready(10'000'000'000); });
  bool enabled = false;
  for (int i = 0;
       i < 2000 && ready.wait_for(std::chrono::milliseconds(0)) != std::future_status::ready; ++i) {
    ASSERT_TRUE(peer.pose(0.0));
    if (!enabled && peer.got_command("enable")) enabled = true;
    ASSERT_TRUE(
        peer.state(enabled ? link::CrtkState::kEnabled : link::CrtkState::kDisabled, enabled));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(ready.get());
  EXPECT_TRUE(enabled);
  ASSERT_TRUE(until(robot, peer, EndpointFault::kNone, 0.0));
  ASSERT_TRUE(robot.read_tool(tp));
  EXPECT_DOUBLE_EQ(tp.p_PI_m.y(), 0.01);

  // 50 cycles of read + write with fresh feedback: no allocation on this thread.
  ToolPose servo;
  servo.p_PI_m = {0.002, 0.01, 0.1};
  servo.R_PS = core::Quat(Eigen::AngleAxisd(0.3, core::Vec3::UnitZ()));
  int64_t allocations = 0;
  for (int i = 0; i < 50; ++i) {
    ASSERT_TRUE(peer.pose(0.001 * i));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    test::AllocGuard guard;
    const bool ok = robot.read_tool(tp);
    const bool w = robot.write_tool(servo, true, 0.25, true);
    allocations += guard.allocations();
    EXPECT_TRUE(ok && w) << follower::endpoint_fault_name(robot.endpoint_fault());
  }
  EXPECT_EQ(allocations, 0);
  // Settled: every servo_cp sent has arrived.
  for (int i = 0; i < 1000; ++i) {
    std::lock_guard l(peer.m);
    if (robot.figures().servo_sent > 0 && peer.servo.size() == robot.figures().servo_sent &&
        !peer.jaw.empty()) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  {
    std::lock_guard l(peer.m);
    ASSERT_GE(peer.servo.size(), 1u);
    EXPECT_EQ(peer.servo.size(), robot.figures().servo_sent);
    const link::CrtkPose& c = peer.servo.back();
    EXPECT_TRUE(c.valid);  // stamp != 0
    EXPECT_NE(c.stamp_ros_ns, 0);
    EXPECT_DOUBLE_EQ(c.position_m[0], 0.002);
    EXPECT_NEAR(c.orientation_xyzw[2], std::sin(0.15), 1e-12);
    ASSERT_FALSE(peer.jaw.empty());
    EXPECT_DOUBLE_EQ(peer.jaw.back().position[0], 0.75);  // 1.0 + 0.25·(0.0 − 1.0)
  }
  // Nothing to send (not engaged, jaw not valid): nothing sent.
  const uint64_t sent = robot.figures().servo_sent;
  ASSERT_TRUE(robot.write_tool(servo, false, 0.0, false));

  // FAULT: held at once, and write_tool() sends nothing.
  ASSERT_TRUE(peer.state(link::CrtkState::kFault, true));
  ASSERT_TRUE(until(robot, peer, EndpointFault::kRobotFault, 0.05));
  EXPECT_GT(robot.fault_cause_ns(), 0);
  const uint64_t withheld = robot.figures().commands_withheld;
  ASSERT_TRUE(robot.write_tool(servo, true, 0.5, true));
  EXPECT_EQ(robot.figures().commands_withheld, withheld + 1);
  // Enabled but not homed: not ready; then ready again.
  ASSERT_TRUE(peer.state(link::CrtkState::kEnabled, false));
  ASSERT_TRUE(until(robot, peer, EndpointFault::kRobotNotReady, 0.05));
  ASSERT_TRUE(peer.state(link::CrtkState::kEnabled, true));
  ASSERT_TRUE(until(robot, peer, EndpointFault::kNone, 0.05));

  // CRTK invalid (stamp 0): held, the sample's content never used; valid again → fine.
  ASSERT_TRUE(peer.pose(0.5, /*stamp=*/0));
  ASSERT_TRUE(until(robot, peer, EndpointFault::kFeedbackMalformed, 0.0, /*publish=*/false));
  ASSERT_FALSE(robot.read_tool(tp));
  EXPECT_DOUBLE_EQ(tp.p_PI_m.x(), 0.05);
  EXPECT_EQ(robot.figures().feedback_invalid, 1u);
  ASSERT_TRUE(until(robot, peer, EndpointFault::kNone, 0.06));

  // Stale: no measured_cp for longer than the window.
  std::this_thread::sleep_for(std::chrono::milliseconds(250));
  EXPECT_FALSE(robot.read_tool(tp));
  EXPECT_EQ(robot.endpoint_fault(), EndpointFault::kFeedbackStale);
  ASSERT_TRUE(until(robot, peer, EndpointFault::kNone, 0.06));

  // Frozen: fresh but bit-identical poses while servo_cp keeps moving (0.05 mm per cycle).
  bool frozen = false;
  for (int i = 0; i < 2000 && !frozen; ++i) {
    ASSERT_TRUE(peer.pose(0.06));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const bool ok = robot.read_tool(tp);
    frozen = !ok && robot.endpoint_fault() == EndpointFault::kFeedbackFrozen;
    if (ok) {
      servo.p_PI_m.x() += 0.00005;
      ASSERT_TRUE(robot.write_tool(servo, true, 0.0, true));
    }
  }
  EXPECT_TRUE(frozen) << follower::endpoint_fault_name(robot.endpoint_fault());
  EXPECT_GE(robot.figures().servo_sent, sent);
  EXPECT_EQ(robot.figures().send_failures, 0u);
}

// An arm that owns its RCM, in process: the measured pose is the last servo pose sent.
class FakeToolArm final : public follower::FollowerRobot, public follower::ToolEndpoint {
 public:
  ToolPose measured;
  bool fault = false;
  int servos = 0, jaws = 0;
  ToolPose last_servo;
  bool read(follower::FollowerFeedback&) noexcept override { return !fault; }
  bool write(const follower::Fr3Vector&, const follower::Fr3Vector&) noexcept override {
    return true;
  }
  follower::ToolEndpoint* tool_endpoint() noexcept override { return this; }
  follower::EndpointFault endpoint_fault() const noexcept override {
    return fault ? EndpointFault::kRobotFault : EndpointFault::kNone;
  }
  bool read_tool(ToolPose& out) noexcept override {
    out = measured;
    return !fault;
  }
  bool write_tool(const ToolPose& servo, bool servo_valid, double,
                  bool jaw_valid) noexcept override {
    if (fault) return true;
    if (servo_valid) {
      ++servos;
      last_servo = servo;
      measured = servo;
    }
    if (jaw_valid) ++jaws;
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

TEST(CrtkFollowerArm, SendsServoPosesOnlyWhileEngagedAndHoldsOnFault) {
  const follower::FollowerConfig cfg;
  FakeToolArm robot;
  // Start 0.12 m down the port axis, shaft along it, roll 0.
  robot.measured.p_PI_m = {0.0, 0.0, 0.12};
  follower::FollowerArm arm(link::Side::kRight, cfg, robot);
  ASSERT_TRUE(arm.owns_rcm());
  ASSERT_TRUE(arm.start(0));
  const double tip0 = arm.state().tip_F_m[0];
  uint32_t seq = 0;
  double x = 0.0;
  int steps = 0;
  int64_t now = 0;
  int64_t allocations = 0;
  for (int k = 0; k < 1000; ++k) {
    now = static_cast<int64_t>(k) * 1'000'000;
    if (k % 5 == 0) {
      if (k > 100 && steps < 60) x = 0.0005 * ++steps;
      arm.on_master_state(sample(++seq, k < 50 ? 0 : 1, x), now);
    }
    test::AllocGuard guard;
    ASSERT_TRUE(arm.step(now));
    allocations += guard.allocations();
    if (k < 50) {
      EXPECT_EQ(robot.servos, 0) << k;  // released: no servo_cp
    }
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(arm.state().state, link::AdapterState::kEngaged);
  EXPECT_GT(robot.servos, 800);
  EXPECT_EQ(robot.jaws, 1000);
  // The target went out in the port frame: its tip maps back onto the adapter's target, the
  // shaft passes through the trocar (rcm 0) and the measured tip moved by s·Δx.
  core::Vec3 tip;
  double roll = 0.0, rcm = 1.0;
  arm.tool_to_port(robot.last_servo, tip, roll, rcm);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(tip[i], arm.adapter().target().tip_F_m[i], 1e-9);
  EXPECT_NEAR(roll, arm.adapter().target().roll_rad, 1e-9);
  EXPECT_LT(rcm, 1e-9);
  EXPECT_NEAR(std::abs(arm.state().tip_F_m[0] - tip0), 0.01, 1e-6);

  // The arm faults: held at once, no servo pose, and following needs a release + engagement.
  robot.fault = true;
  const int servos = robot.servos;
  now += 1'000'000;
  EXPECT_FALSE(arm.step(now));
  EXPECT_EQ(arm.state().state, link::AdapterState::kFault);
  EXPECT_EQ(arm.state().reason, link::HoldReason::kFollowerFault);
  EXPECT_EQ(arm.endpoint_fault(), EndpointFault::kRobotFault);
  robot.fault = false;
  for (int k = 0; k < 20; ++k) {
    now += 1'000'000;
    if (k % 5 == 0) arm.on_master_state(sample(++seq, 1, x + 0.01), now);
    (void)arm.step(now);
  }
  EXPECT_NE(arm.state().state, link::AdapterState::kEngaged);
  EXPECT_EQ(robot.servos, servos);
  arm.on_master_state(sample(++seq, 0, x), now + 5'000'000);
  (void)arm.step(now + 5'000'000);
  EXPECT_EQ(arm.state().state, link::AdapterState::kReleased);
  arm.on_master_state(sample(++seq, 1, x), now + 10'000'000);
  (void)arm.step(now + 10'000'000);
  EXPECT_EQ(arm.state().state, link::AdapterState::kEngaged);
}

}  // namespace

namespace {

TEST(CrtkConfig, BadValuesAreSetupErrorsNamingTheKey) {
  auto error_of = [](const openmaster::follower::CrtkConfig& c) {
    try {
      openmaster::follower::validate(c, "f.yaml");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  openmaster::follower::CrtkConfig c;
  EXPECT_EQ(error_of(c), "");
  EXPECT_EQ(openmaster::follower::crtk_topic(c, true, c.measured_cp),
            "/openmaster/right/measured_cp");
  c.namespace_right = "PSM1";
  EXPECT_NE(error_of(c).find("f.yaml: crtk.namespace_right"), std::string::npos) << error_of(c);
  c = {};
  c.namespace_left = c.namespace_right;
  EXPECT_NE(error_of(c).find("crtk.namespace_left"), std::string::npos);
  c = {};
  c.measured_cp = "/PSM1/measured_cp";
  EXPECT_NE(error_of(c).find("crtk.measured_cp"), std::string::npos);
  c = {};
  c.feedback_timeout_s = 0.0;
  EXPECT_NE(error_of(c).find("crtk.feedback_timeout_s"), std::string::npos);
  c = {};
  c.frozen_command_m = 0.0;
  EXPECT_NE(error_of(c).find("crtk.frozen_command_m"), std::string::npos);
}

}  // namespace
