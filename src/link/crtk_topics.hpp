#pragma once
// The CRTK topics of an arm that owns its RCM (dVRK PSM or any CRTK robot; endpoints.md §2),
// over raw CycloneDDS with ROS 2 names and types, for the crtk endpoint and the test robot that
// answers it. Both directions of each message, so either end is built from these:
//   servo_cp, measured_cp     geometry_msgs/msg/PoseStamped   (PoseWriter / PoseReader)
//   state_command             crtk_msgs/msg/StringStamped     (StringStampedWriter / Reader)
//   operating_state           crtk_msgs/msg/OperatingState    (OperatingStateWriter / Reader)
//   jaw/servo_jp, jaw/measured_js: sensor_msgs/msg/JointState (JointWriter / JointStateReader,
//                             link/ros2_joint.hpp)
// CRTK's invalid-data convention is honoured both ways: a writer given stamp 0 sends stamp 0, and
// readers report a sample with stamp 0 as invalid (`valid` false) without using its content.
// Readers drop malformed samples (non-finite pose, non-unit quaternion, unknown state) with a
// count; handlers run on CycloneDDS's receive thread (short, non-blocking). Every endpoint is on
// a participant of its own in the domain `participant` created (its loopback confinement). No DDS
// type in this header.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "link/dds_transport.hpp"
#include "link/ros2_joint.hpp"

namespace openmaster::link {

struct CrtkPose {
  int64_t stamp_ros_ns = 0;                            // header.stamp, ns (0: invalid, CRTK)
  int64_t receive_ns = 0;                              // readers: CLOCK_MONOTONIC arrival, ns
  std::array<double, 3> position_m{};                  // m, in the arm's frame (frame_id)
  std::array<double, 4> orientation_xyzw{0, 0, 0, 1};  // unit quaternion x y z w
  bool valid = false;                                  // readers: stamp != 0
};

struct CrtkOperating {
  int64_t stamp_ros_ns = 0;
  int64_t receive_ns = 0;
  CrtkState state = CrtkState::kDisabled;
  bool is_homed = false;
  bool is_busy = false;
  // Ready for servo commands: ENABLED and homed (CRTK).
  [[nodiscard]] bool ready() const { return state == CrtkState::kEnabled && is_homed; }
};

struct CrtkString {
  int64_t stamp_ros_ns = 0;
  int64_t receive_ns = 0;
  std::array<char, 32> text{};  // "enable", "disable", … (truncated to 31 bytes)
};

class PoseWriter {
 public:
  PoseWriter(DdsParticipant& participant, const std::string& ros_topic, const std::string& frame_id,
             Ros2Qos qos);
  ~PoseWriter();
  PoseWriter(const PoseWriter&) = delete;
  PoseWriter& operator=(const PoseWriter&) = delete;
  // No allocation in OpenMaster code (dds_write allocates: call it off the 1 kHz path).
  [[nodiscard]] bool publish(const CrtkPose& pose) noexcept;
  [[nodiscard]] int matched_subscribers() const;
  [[nodiscard]] const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class PoseReader {
 public:
  PoseReader(DdsParticipant& participant, const std::string& ros_topic, Ros2Qos qos,
             std::function<void(const CrtkPose&)> handler);
  ~PoseReader();
  PoseReader(const PoseReader&) = delete;
  PoseReader& operator=(const PoseReader&) = delete;
  [[nodiscard]] uint64_t received() const;
  [[nodiscard]] uint64_t malformed() const;  // non-finite or not a unit quaternion (not handed on)
  [[nodiscard]] int matched_publishers() const;
  [[nodiscard]] const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class StringStampedWriter {
 public:
  StringStampedWriter(DdsParticipant& participant, const std::string& ros_topic, Ros2Qos qos);
  ~StringStampedWriter();
  StringStampedWriter(const StringStampedWriter&) = delete;
  StringStampedWriter& operator=(const StringStampedWriter&) = delete;
  [[nodiscard]] bool publish(const char* text, int64_t ros_time_ns) noexcept;
  [[nodiscard]] int matched_subscribers() const;
  [[nodiscard]] const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class StringStampedReader {
 public:
  StringStampedReader(DdsParticipant& participant, const std::string& ros_topic, Ros2Qos qos,
                      std::function<void(const CrtkString&)> handler);
  ~StringStampedReader();
  StringStampedReader(const StringStampedReader&) = delete;
  StringStampedReader& operator=(const StringStampedReader&) = delete;
  [[nodiscard]] int matched_publishers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class OperatingStateWriter {
 public:
  OperatingStateWriter(DdsParticipant& participant, const std::string& ros_topic, Ros2Qos qos);
  ~OperatingStateWriter();
  OperatingStateWriter(const OperatingStateWriter&) = delete;
  OperatingStateWriter& operator=(const OperatingStateWriter&) = delete;
  [[nodiscard]] bool publish(const CrtkOperating& state) noexcept;
  [[nodiscard]] int matched_subscribers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class OperatingStateReader {
 public:
  OperatingStateReader(DdsParticipant& participant, const std::string& ros_topic, Ros2Qos qos,
                       std::function<void(const CrtkOperating&)> handler);
  ~OperatingStateReader();
  OperatingStateReader(const OperatingStateReader&) = delete;
  OperatingStateReader& operator=(const OperatingStateReader&) = delete;
  [[nodiscard]] uint64_t malformed() const;  // unknown state strings (not handed on)
  [[nodiscard]] int matched_publishers() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace openmaster::link
