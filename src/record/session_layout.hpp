#pragma once
// The channels of an OpenMaster session recording (one MCAP file per session, ros2 profile, CDR
// messages, ros2msg schemas). Per hand, topic = "/openmaster/<side>/<suffix>", side "right"/"left".
// The writer (the `sim`, `console` and `follower` commands) and the reader (`analyze`) share this.

#include <array>
#include <string>
#include <string_view>

namespace openmaster::record::session {

struct ChannelSpec {
  std::string_view suffix;
  std::string_view type;  // ROS 2 type name
  std::string_view what;
};

inline constexpr ChannelSpec kMasterState{"master_state", "openmaster_msgs/msg/MasterState",
                                          "the 96-byte master state, as on the wire"};
inline constexpr ChannelSpec kLeaderJoints{
    "leader/measured_js", "sensor_msgs/msg/JointState",
    "console arm q1..q8: position rad, velocity rad/s, effort N·m (measured: the drive's "
    "reported torque for q1..q6, the wrist law's output torque for q7, q8)"};
inline constexpr ChannelSpec kLeaderTorque{
    "leader/servo_jf", "sensor_msgs/msg/JointState",
    "commanded joint torques τ_m of Eq. 1 (effort, N·m), joints 1..6"};
inline constexpr ChannelSpec kWrist{"wrist/state", "openmaster_msgs/msg/WristState",
                                    "wrist angles, currents, temperatures, duty, protection"};
inline constexpr ChannelSpec kGrasp{"grasp", "openmaster_msgs/msg/GraspState",
                                    "raw and normalised grasp"};
inline constexpr ChannelSpec kClutch{"clutch", "openmaster_msgs/msg/ClutchState",
                                     "pedal edges and the debounced clutch"};
inline constexpr ChannelSpec kFollowerState{
    "follower_state", "openmaster_msgs/msg/FollowerState",
    "adapter state and reason, measured tip, target, RCM deviation"};
inline constexpr ChannelSpec kToolTarget{"tool_target", "openmaster_msgs/msg/ToolTarget",
                                         "the adapter's tip target for the RCM controller"};
inline constexpr ChannelSpec kFollowerJoints{"follower/measured_js", "sensor_msgs/msg/JointState",
                                             "FR3 joints 1..7: position rad, velocity rad/s"};
inline constexpr ChannelSpec kTiming{
    "timing", "openmaster_msgs/msg/Timing",
    "sampled, published, received, target-updated stamps per sample"};
inline constexpr ChannelSpec kTruth{"operator/truth", "openmaster_msgs/msg/OperatorTruth",
                                    "simulated operator's ground truth"};

inline constexpr std::array<ChannelSpec, 11> kAllChannels{
    kMasterState,   kLeaderJoints, kLeaderTorque,   kWrist,  kGrasp, kClutch,
    kFollowerState, kToolTarget,   kFollowerJoints, kTiming, kTruth};

// The practice scene's channels (recorded only when the follower runs the practice scene): one
// per hand, and two for the scene itself on "/openmaster/scene/<suffix>".
inline constexpr ChannelSpec kInstrument{
    "follower/instrument", "openmaster_msgs/msg/InstrumentState",
    "the practice instrument: wrist and jaw angles, grip point, jaw frame, contact forces (S)"};
inline constexpr ChannelSpec kSceneObjects{"objects", "openmaster_msgs/msg/PracticeObjects",
                                           "the practice pieces' poses, their board and zone (S)"};
inline constexpr ChannelSpec kSceneTissue{"tissue", "openmaster_msgs/msg/TissueState",
                                          "the soft sac's surface elements and its bed (S)"};

inline std::string scene_topic(const ChannelSpec& spec) {
  return "/openmaster/scene/" + std::string(spec.suffix);
}

inline std::string topic(std::string_view side, const ChannelSpec& spec) {
  return "/openmaster/" + std::string(side) + "/" + std::string(spec.suffix);
}

// Splits "/openmaster/<side>/<suffix>"; false for other topics.
inline bool split_topic(std::string_view topic, std::string_view& side, std::string_view& suffix) {
  constexpr std::string_view kPrefix = "/openmaster/";
  if (topic.substr(0, kPrefix.size()) != kPrefix) return false;
  topic.remove_prefix(kPrefix.size());
  const auto slash = topic.find('/');
  if (slash == std::string_view::npos) return false;
  side = topic.substr(0, slash);
  suffix = topic.substr(slash + 1);
  return side == "right" || side == "left";
}

// Name of the MCAP metadata record describing the session (seed, scenario, configuration).
inline constexpr std::string_view kSessionMetadata = "openmaster.session";

}  // namespace openmaster::record::session
