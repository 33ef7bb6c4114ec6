#pragma once
// Patient-side endpoints (issue 21): what an arm's tool target becomes and where its feedback
// comes from, chosen per follower in its YAML (`endpoint: sim | ros2_joint | crtk`):
//   sim         the built-in simulated FR3 (sim::FollowerWorld, in process): joint commands from
//               OpenMaster's RCM controller, joint state back (the behaviour before endpoints);
//   ros2_joint  OpenMaster's RCM controller runs at 1 kHz on its own kinematic model of the arm
//               and sends joint targets over ROS 2 (sensor_msgs/JointState, or
//               std_msgs/Float64MultiArray for a forward command controller, or
//               trajectory_msgs/JointTrajectory for a joint trajectory controller); the robot or
//               simulator executes them and reports sensor_msgs/JointState, matched by joint name
//               (follower/ros2_joint_robot.hpp);
//   crtk        for arms that own their RCM (dVRK PSM, CRTK robots): the tool target in the arm's
//               RCM frame as servo_cp + the jaw as jaw/servo_jp + state_command out, measured_cp +
//               jaw/measured_js + operating_state in (follower/crtk_robot.hpp).
// The jaw is a channel of its own: ToolTarget::jaw (0 open … 1 closed) becomes the jaw joint's
// position (jaw_open_rad … jaw_closed_rad) in the same command.
// Every endpoint fault holds the arm's adapter (HoldReason kFollowerFault, with the
// EndpointFault below as the detail) exactly as a stale master stream does; recovery takes a
// released sample and a new engagement. Frames and units: DESIGN.md §3.

#include <cstdint>
#include <string>
#include <vector>

namespace openmaster::follower {

enum class EndpointKind : uint8_t { kSim = 0, kRos2Joint = 1, kCrtk = 2 };
const char* endpoint_kind_name(EndpointKind k);  // "sim", "ros2_joint", "crtk"

// Why an endpoint holds its arm (the detail behind HoldReason::kFollowerFault).
enum class EndpointFault : uint8_t {
  kNone = 0,
  kNoFeedback,         // no valid feedback received yet
  kFeedbackStale,      // the newest valid feedback is older than feedback_timeout_s
  kFeedbackMalformed,  // feedback with a missing joint name, NaN/Inf or wrong array lengths
  kFeedbackFrozen,     // reported joints bit-identical for feedback_timeout_s while the command
                       // moved more than frozen_command_rad: a frozen arm or driver
  kDiverged,           // measured joints farther than divergence_max_rad from the command
  kRobotFault,         // the robot reports a fault (CRTK FAULT, a reflex)
  kRobotNotReady,      // the robot is not enabled and homed (CRTK)
};
const char* endpoint_fault_name(EndpointFault f);  // "none", "feedback_stale", …

// Command message of the ros2_joint endpoint.
enum class JointCommandType : uint8_t {
  kJointState = 0,         // sensor_msgs/msg/JointState (Isaac Sim's Articulation Controller)
  kFloat64MultiArray = 1,  // std_msgs/msg/Float64MultiArray (forward command controller)
  kJointTrajectory = 2,    // trajectory_msgs/msg/JointTrajectory (joint trajectory controller)
};

// ros2_joint endpoint, one per follower (both arms; "<side>" in a topic becomes right/left).
struct Ros2JointConfig {
  std::string command_topic = "/openmaster/<side>/joint_command";  // ROS name
  JointCommandType command_type = JointCommandType::kJointState;
  std::string feedback_topic = "/openmaster/<side>/joint_states";  // sensor_msgs/JointState
  // The arm's 7 joints in the robot's names, in FR3 order (joint 1 … 7).
  std::vector<std::string> joint_names{"fr3_joint1", "fr3_joint2", "fr3_joint3", "fr3_joint4",
                                       "fr3_joint5", "fr3_joint6", "fr3_joint7"};
  // The jaw as an extra named joint of the command ("": no jaw channel). Feedback may carry it.
  std::string jaw_joint = "instrument_jaw";
  double jaw_open_rad = 1.0;        // jaw joint position for jaw = 0 (open), rad
  double jaw_closed_rad = 0.0;      // … for jaw = 1 (closed), rad
  bool send_velocity = true;        // JointState / JointTrajectory carry the velocity feed-forward
  double publish_rate_hz = 1000.0;  // command rate (a divisor of 1 kHz is exact), Hz
  bool reliable = true;             // QoS reliability (Isaac Sim default: reliable)
  int history_depth = 10;           // QoS keep-last depth (Isaac Sim default: 10)
  // No valid feedback for longer than this → hold (kFeedbackStale), s. 18 ms: with the 1 ms
  // tick the hold is in place within 20 ms of the last valid sample.
  double feedback_timeout_s = 0.018;
  // Measured joint farther than this from the last sent command → hold (kDiverged), rad.
  double divergence_max_rad = 0.1;
  // Reported joints that stay bit-identical for feedback_timeout_s while the command moves more
  // than this → hold (kFeedbackFrozen), rad.
  double frozen_command_rad = 0.002;
  double start_timeout_s = 30.0;  // wait this long for the first feedback before giving up, s
  template <class V>
  void visit(V& v) {
    v("command_topic", command_topic);
    v.choice("command_type", command_type,
             {{"joint_state", JointCommandType::kJointState},
              {"float64_multi_array", JointCommandType::kFloat64MultiArray},
              {"joint_trajectory", JointCommandType::kJointTrajectory}});
    v("feedback_topic", feedback_topic);
    v("joint_names", joint_names);
    v("jaw_joint", jaw_joint);
    v("jaw_open_rad", jaw_open_rad);
    v("jaw_closed_rad", jaw_closed_rad);
    v("send_velocity", send_velocity);
    v("publish_rate_hz", publish_rate_hz);
    v("reliable", reliable);
    v("history_depth", history_depth);
    v("feedback_timeout_s", feedback_timeout_s);
    v("divergence_max_rad", divergence_max_rad);
    v("frozen_command_rad", frozen_command_rad);
    v("start_timeout_s", start_timeout_s);
  }
};

// Throws core::ConfigError naming `source` and the key on a value out of range.
void validate(const Ros2JointConfig& config, const char* source);

// crtk endpoint, one per follower (both arms). Each arm is a CRTK namespace (a dVRK PSM:
// /PSM1); its topics are the namespace + the relative names below. Poses are in the arm's RCM
// frame, which is the follower's port frame P of that arm (follower.right/left: trocar_F_m,
// port_F_xyzw): position of the tip I in P, orientation R_PS of the shaft frame S (z along the
// shaft, toward the tip).
struct CrtkConfig {
  std::string namespace_right = "/openmaster/right";  // ROS namespace of the right arm
  std::string namespace_left = "/openmaster/left";    // … of the left arm
  std::string servo_cp = "servo_cp";                  // out, geometry_msgs/msg/PoseStamped
  std::string jaw_servo_jp = "jaw/servo_jp";          // out, sensor_msgs/msg/JointState
  std::string state_command = "state_command";        // out, crtk_msgs/msg/StringStamped
  std::string measured_cp = "measured_cp";            // in (dVRK with a base frame: local/…)
  std::string jaw_measured_js = "jaw/measured_js";    // in, sensor_msgs/msg/JointState
  std::string operating_state = "operating_state";    // in, crtk_msgs/msg/OperatingState
  std::string frame_id = "<side>_rcm";                // servo_cp header.frame_id
  std::string jaw_joint = "jaw";                      // the jaw's joint name
  double jaw_open_rad = 1.0;                          // jaw position for jaw = 0 (open), rad
  double jaw_closed_rad = 0.0;                        // … for jaw = 1 (closed), rad
  double publish_rate_hz = 1000.0;  // servo_cp / jaw rate (a divisor of 1 kHz is exact), Hz
  bool reliable = true;             // QoS reliability of every topic
  int history_depth = 10;           // QoS keep-last depth
  // No valid measured_cp for longer than this → hold (kFeedbackStale), s (18 ms: the hold is in
  // place within 20 ms of the last valid sample with the 1 ms tick).
  double feedback_timeout_s = 0.018;
  // measured_cp bit-identical for feedback_timeout_s while servo_cp moved more than this →
  // hold (kFeedbackFrozen), m.
  double frozen_command_m = 0.0002;
  bool enable_on_start = true;    // send "enable" (and "home" if not homed) until the arm is ready
  bool disable_on_exit = false;   // send "disable" when the follower ends (powers the arm down)
  double start_timeout_s = 30.0;  // wait this long for a ready arm with a valid pose, s
  template <class V>
  void visit(V& v) {
    v("namespace_right", namespace_right);
    v("namespace_left", namespace_left);
    v("servo_cp", servo_cp);
    v("jaw_servo_jp", jaw_servo_jp);
    v("state_command", state_command);
    v("measured_cp", measured_cp);
    v("jaw_measured_js", jaw_measured_js);
    v("operating_state", operating_state);
    v("frame_id", frame_id);
    v("jaw_joint", jaw_joint);
    v("jaw_open_rad", jaw_open_rad);
    v("jaw_closed_rad", jaw_closed_rad);
    v("publish_rate_hz", publish_rate_hz);
    v("reliable", reliable);
    v("history_depth", history_depth);
    v("feedback_timeout_s", feedback_timeout_s);
    v("frozen_command_m", frozen_command_m);
    v("enable_on_start", enable_on_start);
    v("disable_on_exit", disable_on_exit);
    v("start_timeout_s", start_timeout_s);
  }
};

// Throws core::ConfigError naming `source` and the key on a value out of range.
void validate(const CrtkConfig& config, const char* source);

// The ROS name of one of an arm's CRTK topics: its namespace + "/" + `relative`.
[[nodiscard]] std::string crtk_topic(const CrtkConfig& config, bool right,
                                     const std::string& relative);

// `topic` with every "<side>" replaced by "right" / "left".
[[nodiscard]] std::string topic_for_side(const std::string& topic, bool right);

}  // namespace openmaster::follower
