#pragma once
// The follower arm as the RCM controller sees it: an FR3 (7 joints) commanded by joint position
// and velocity at 1 kHz, plus the jaw. Implemented by the built-in simulated follower
// (src/sim/follower_*), by the ros2_joint endpoint (follower/ros2_joint_robot.hpp: joint targets
// out, joint states in, over ROS 2 topics) and, on hardware, by a libfranka-side adapter.
// An arm that owns its RCM (the crtk endpoint, follower/crtk_robot.hpp) is a FollowerRobot too,
// whose tool_endpoint() is not null: FollowerArm then sends it the adapter's tool target as a
// pose in the arm's RCM frame (ToolEndpoint) instead of running its own RCM controller. No
// MuJoCo, DDS or vendor types here.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "core/se3.hpp"

#include "follower/endpoint.hpp"

namespace openmaster::follower {

inline constexpr int kFr3Joints = 7;
using Fr3Vector = Eigen::Matrix<double, kFr3Joints, 1>;

struct FollowerFeedback {
  int64_t stamp_ns = -1;                   // follower clock when measured, ns (−1: none yet)
  Fr3Vector q_rad = Fr3Vector::Zero();     // measured joint positions, rad
  Fr3Vector qd_rad_s = Fr3Vector::Zero();  // measured joint velocities, rad/s
  bool fault = false;                      // robot reports a fault / reflex
};

// A tool pose in the arm's RCM frame P (follower.right/left port frame): tip position p_PI and
// shaft frame orientation R_PS (z along the shaft, toward the tip).
struct ToolPose {
  int64_t stamp_ns = -1;                     // CLOCK_MONOTONIC arrival (measured), ns
  core::Vec3 p_PI_m = core::Vec3::Zero();    // m
  core::Quat R_PS = core::Quat::Identity();  // unit quaternion
};

// The tool-level channel of an arm that owns its RCM. RT-safe: no allocation, no blocking.
class ToolEndpoint {
 public:
  virtual ~ToolEndpoint() = default;
  // The newest measured pose; false (with FollowerRobot::endpoint_fault() saying why) when the
  // arm is not fit to follow: no/stale/invalid pose, FAULT, not ENABLED and homed, frozen.
  [[nodiscard]] virtual bool read_tool(ToolPose& measured) noexcept = 0;
  // One 1 kHz cycle: `servo` is sent only if servo_valid (an engaged hand's validated target),
  // the jaw (0 open … 1 closed) only if jaw_valid; while read_tool() fails nothing is sent.
  [[nodiscard]] virtual bool write_tool(const ToolPose& servo, bool servo_valid, double jaw,
                                        bool jaw_valid) noexcept = 0;
};

class FollowerRobot {
 public:
  virtual ~FollowerRobot() = default;
  [[nodiscard]] virtual bool read(FollowerFeedback& out) noexcept = 0;
  // One 1-kHz joint command: desired position (rad) and velocity feed-forward (rad/s).
  [[nodiscard]] virtual bool write(const Fr3Vector& q_cmd_rad,
                                   const Fr3Vector& qd_cmd_rad_s) noexcept = 0;
  // The jaw command of the same cycle, 0 open … 1 closed (called before write()). An endpoint
  // without a jaw channel ignores it (the built-in simulated FR3 has jaws in its practice scene
  // only).
  virtual void set_jaw(double /*jaw*/) noexcept {}
  // The articulated instrument's wrist command (pitch, yaw) of the same cycle, rad
  // (EndpointAdapter::instrument_wrist_rad); an endpoint whose instrument is straight ignores it.
  virtual void set_instrument_wrist(const std::array<double, 2>& /*pitch_yaw_rad*/) noexcept {}
  // Why the last read() failed, or kNone (an endpoint that only fails by read()'s result
  // reports kNoFeedback then). RT-safe.
  [[nodiscard]] virtual EndpointFault endpoint_fault() const noexcept {
    return EndpointFault::kNone;
  }
  // When the cause of the current fault arose (CLOCK_MONOTONIC ns: the newest valid feedback's
  // arrival for a stale stream, the bad sample's arrival, …); 0: none.
  [[nodiscard]] virtual int64_t fault_cause_ns() const noexcept { return 0; }
  // Not null for an arm that owns its RCM (it takes tool poses, not joint commands).
  [[nodiscard]] virtual ToolEndpoint* tool_endpoint() noexcept { return nullptr; }
};

}  // namespace openmaster::follower
