#pragma once
// Joint-level ROS 2 topics over raw CycloneDDS (ecosystem.md §3), for the patient-side endpoints
// (follower/endpoint.hpp) and the external robot that answers them (`openmaster robot-sim`):
//   JointWriter  publishes joint targets or states with fixed joint names, as
//                sensor_msgs/msg/JointState            (Isaac Sim "ROS2 Subscribe Joint State",
//                                                       and every robot's joint_states),
//                std_msgs/msg/Float64MultiArray        (ros2_controllers forward command
//                                                       controller, <controller>/commands), or
//                trajectory_msgs/msg/JointTrajectory   (joint trajectory controller: one point,
//                                                       time_from_start = one period);
//   JointStateReader  receives sensor_msgs/msg/JointState and matches it to configured joint
//                names (any order, extra names ignored); a sample with a missing name, NaN/Inf,
//                sequences of unequal length or more than kMaxJoints entries is delivered as
//                malformed with the reason and the joint it concerns, never half-filled.
// Topics are given by their ROS name ("/openmaster/right/joint_command" → DDS "rt/openmaster/
// right/joint_command"); types are the ROS ones (sensor_msgs::msg::dds_::JointState_, …), XCDR1,
// keyless, so ROS 2 nodes match them with no bridge. QoS: reliable or best effort, volatile,
// keep-last `depth` (Isaac Sim's subscriber default: reliable, keep-last 10).
//
// Every endpoint is created on its own CycloneDDS participant in the domain that `participant`
// created (dds_config_xml: by default interface lo, multicast off, peer localhost), so it is
// confined exactly as the link's own topics are. No DDS type appears in this header.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "link/dds_transport.hpp"

namespace openmaster::link {

inline constexpr std::size_t kMaxJoints = 16;

enum class JointMessageType : uint8_t {
  kJointState = 0,         // sensor_msgs/msg/JointState
  kFloat64MultiArray = 1,  // std_msgs/msg/Float64MultiArray
  kJointTrajectory = 2,    // trajectory_msgs/msg/JointTrajectory
};
const char* joint_message_type_name(JointMessageType t);  // the ROS type, e.g. "sensor_msgs/..."

struct Ros2Qos {
  bool reliable = true;  // RELIABLE (false: BEST_EFFORT)
  int depth = 10;        // KEEP_LAST depth, samples (>= 1)
};

// "rt" + the fully qualified ROS name; throws std::invalid_argument naming `what` if the name is
// empty, does not start with '/', ends with '/' or holds characters ROS names do not allow.
[[nodiscard]] std::string ros2_dds_topic(std::string_view ros_topic, std::string_view what);

class JointWriter {
 public:
  // `names`: the joints of every sample, in order (1..kMaxJoints, non-empty, distinct).
  // `period_s`: JointTrajectory's time_from_start. Throws std::invalid_argument / runtime_error
  // with the topic named.
  JointWriter(DdsParticipant& participant, const std::string& ros_topic, JointMessageType type,
              const std::vector<std::string>& names, Ros2Qos qos, double period_s = 0.001);
  ~JointWriter();
  JointWriter(const JointWriter&) = delete;
  JointWriter& operator=(const JointWriter&) = delete;

  // One sample: positions (names.size() values) and, if not empty, velocities; header stamp =
  // ros_time_ns (wall clock, ns since the epoch; 0 = CRTK "invalid"). No allocation in
  // OpenMaster code (CycloneDDS's dds_write allocates; call it off the 1 kHz path). False: wrong
  // sizes or DDS refused the write.
  [[nodiscard]] bool publish(std::span<const double> position, std::span<const double> velocity,
                             int64_t ros_time_ns) noexcept;
  [[nodiscard]] int matched_subscribers() const;
  [[nodiscard]] bool wait_for_subscribers(int count, int64_t timeout_ns) const;
  [[nodiscard]] const std::string& topic() const;  // DDS name

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

enum class JointSampleError : uint8_t {
  kNone = 0,
  kMissingName,     // a required joint name is not in the message (`joint` = its index)
  kLengthMismatch,  // position (or a non-empty velocity/effort) not one value per name
  kNonFinite,       // NaN or ±Inf in a matched position or velocity (`joint` = its index)
  kTooManyJoints,   // more than 4·kMaxJoints names
  kDuplicateName,   // a configured name appears twice
};
const char* joint_sample_error_name(JointSampleError e);

// One received JointState, matched to the reader's names (index i = names[i]).
struct JointSample {
  int64_t receive_ns = 0;     // CLOCK_MONOTONIC when taken, ns
  int64_t stamp_ros_ns = 0;   // header.stamp, ns (0: the sender marked it invalid, CRTK)
  uint64_t writer = 0;        // DDS publication handle
  int count = 0;              // names matched (= the reader's names when ok)
  bool has_velocity = false;  // the message carried velocities
  std::array<bool, kMaxJoints> present{};     // optional names: whether they were there
  std::array<double, kMaxJoints> position{};  // rad or m
  std::array<double, kMaxJoints> velocity{};  // rad/s or m/s (0 without)
  JointSampleError error = JointSampleError::kNone;
  int joint = -1;  // the joint the error concerns (-1: none / the whole message)
  [[nodiscard]] bool ok() const { return error == JointSampleError::kNone; }
};
using JointSampleHandler = std::function<void(const JointSample&)>;

class JointStateReader {
 public:
  // `names`: the joints to extract; the first `required` must be present, the rest are optional
  // (e.g. a jaw). The handler runs on CycloneDDS's receive thread (short, non-blocking).
  JointStateReader(DdsParticipant& participant, const std::string& ros_topic,
                   const std::vector<std::string>& names, std::size_t required, Ros2Qos qos,
                   JointSampleHandler handler);
  ~JointStateReader();
  JointStateReader(const JointStateReader&) = delete;
  JointStateReader& operator=(const JointStateReader&) = delete;

  [[nodiscard]] uint64_t received() const;
  [[nodiscard]] uint64_t malformed() const;
  [[nodiscard]] int matched_publishers() const;
  [[nodiscard]] bool wait_for_publishers(int count, int64_t timeout_ns) const;
  [[nodiscard]] const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes one raw JointState with arbitrary content (names, positions, velocities, stamp): for
// fault injection by the test robot (missing names, NaN, wrong lengths). Setup-time API (it
// allocates); false if DDS refused the write.
class RawJointStateWriter {
 public:
  RawJointStateWriter(DdsParticipant& participant, const std::string& ros_topic, Ros2Qos qos);
  ~RawJointStateWriter();
  RawJointStateWriter(const RawJointStateWriter&) = delete;
  RawJointStateWriter& operator=(const RawJointStateWriter&) = delete;
  [[nodiscard]] bool publish(const std::vector<std::string>& names,
                             const std::vector<double>& position,
                             const std::vector<double>& velocity, int64_t ros_time_ns);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace openmaster::link
