#pragma once
// One patient-side arm: EndpointAdapter + RcmController + a FollowerRobot, wired the same way for
// the simulated and the real FR3. The 200 Hz side calls on_master_state / on_decode_error; the
// 1 kHz loop calls step(), which reads the robot, checks staleness, runs the RCM step, writes the
// joint command (and the jaw) and feeds the measured tip back to the adapter. A failed read
// (an endpoint fault: follower/endpoint.hpp) holds the adapter with kFollowerFault; when reads
// succeed again the controller restarts from the measured joints. No allocation after start();
// single thread (the caller serialises 200 Hz events into the 1 kHz thread, e.g. via an SPSC ring).
// An arm that owns its RCM (FollowerRobot::tool_endpoint(), the crtk endpoint) takes the
// adapter's target as a tool pose in its RCM frame P instead: step() reads its measured pose
// (tip and roll in F for the adapter, the shaft line's distance from the trocar as
// rcm_deviation_m), and sends the target — tip clamped to the port's cone and depth, shaft
// through the trocar, roll about it — only while the hand is engaged and the endpoint healthy;
// the jaw while released or engaged. This arm's own RCM controller is not used then.

#include <cstdint>

#include "follower/endpoint_adapter.hpp"
#include "follower/follower_config.hpp"
#include "follower/follower_robot.hpp"
#include "follower/rcm_controller.hpp"
#include "link/messages.hpp"

namespace openmaster::follower {

class FollowerArm {
 public:
  // Uses config.right or config.left by side. The robot must outlive the arm.
  FollowerArm(link::Side side, const FollowerConfig& config, FollowerRobot& robot);

  // Reads the robot, starts the controller at the measured joints and enables the adapter.
  // Returns false if the robot gives no feedback (the arm stays disabled).
  [[nodiscard]] bool start(int64_t now_ns);
  void stop();  // adapter disabled: the follower holds

  AdapterEvent on_master_state(const link::MasterState& sample, int64_t now_ns);
  AdapterEvent on_decode_error(int64_t now_ns);
  // One 1 kHz period. Returns false if the robot could not be read or written (the adapter is
  // then in Fault with kFollowerFault and the last command is held).
  bool step(int64_t now_ns);

  [[nodiscard]] const link::FollowerState& state() const { return state_; }
  [[nodiscard]] EndpointAdapter& adapter() { return adapter_; }
  [[nodiscard]] const EndpointAdapter& adapter() const { return adapter_; }
  [[nodiscard]] RcmController& rcm() { return rcm_; }
  [[nodiscard]] const FollowerFeedback& feedback() const { return fb_; }
  // The endpoint's reason for the current follower fault (kNone: none; kRobotFault: the robot
  // reported a fault in good feedback), as of the last step().
  [[nodiscard]] EndpointFault endpoint_fault() const { return endpoint_fault_; }
  [[nodiscard]] FollowerRobot& robot() { return robot_; }
  // The arm owns its RCM (tool poses out, measured pose in).
  [[nodiscard]] bool owns_rcm() const { return tool_ != nullptr; }
  // Tool pose in the port frame P ↔ tip (F) and roll of this arm's port (RT-safe).
  void tool_to_port(const ToolPose& pose, core::Vec3& tip_F_m, double& roll_rad,
                    double& rcm_m) const;
  [[nodiscard]] bool port_to_tool(const link::ToolTarget& target, ToolPose& pose) const;

 private:
  bool step_tool(int64_t now_ns);

  link::Side side_;
  FollowerRobot& robot_;
  ToolEndpoint* tool_ = nullptr;
  ToolPose tool_measured_;
  ToolPose tool_servo_;
  RcmController rcm_;
  EndpointAdapter adapter_;
  FollowerFeedback fb_;
  link::FollowerState state_;
  bool started_ = false;
  bool read_ok_ = true;
  EndpointFault endpoint_fault_ = EndpointFault::kNone;
};

}  // namespace openmaster::follower
