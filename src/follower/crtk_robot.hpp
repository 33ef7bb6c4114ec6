#pragma once
// The crtk endpoint of one arm (follower/endpoint.hpp): an arm that owns its RCM — a dVRK PSM,
// any CRTK robot, or `openmaster robot-sim --endpoint crtk` — in another process, over its CRTK
// topics (link/crtk_topics.hpp; names from CrtkConfig, e.g. /PSM1/servo_cp):
//
//   out: servo_cp         geometry_msgs/msg/PoseStamped  the engaged hand's validated tool target,
//                         in the arm's RCM frame (ToolEndpoint::write_tool, 1 kHz decimated to
//                         publish_rate_hz); header.stamp = wall-clock time of the command, never
//                         0 (no command is ever sent invalid or from an unvalidated target);
//        jaw/servo_jp     sensor_msgs/msg/JointState     the jaw joint's position, when it changes
//                         and at least every 10 commands;
//        state_command    crtk_msgs/msg/StringStamped    "enable", "home", "disable" (setup time);
//   in:  measured_cp      geometry_msgs/msg/PoseStamped  the tool pose in the RCM frame;
//        jaw/measured_js  sensor_msgs/msg/JointState     the jaw (kept for display, not checked);
//        operating_state  crtk_msgs/msg/OperatingState   DISABLED / ENABLED / PAUSED / FAULT,
//        homed.
//
// read_tool() gives the newest valid measured_cp and fails (the hand holds: FollowerArm) with:
//   kRobotFault         operating_state FAULT;
//   kFeedbackMalformed  the newest measured_cp was invalid (CRTK: header stamp 0) or malformed
//                       (non-finite, not a unit quaternion: dropped by the reader) — never used;
//   kNoFeedback         no valid measured_cp yet;
//   kFeedbackStale      the newest valid measured_cp is older than feedback_timeout_s;
//   kRobotNotReady      the arm is not ENABLED and homed (or its operating_state had stamp 0):
//                       engagement is allowed only while it is;
//   kFeedbackFrozen     measured_cp bit-identical for feedback_timeout_s while servo_cp moved more
//                       than frozen_command_m (a frozen arm or driver republishing old values).
// While read_tool() fails, write_tool() sends nothing: the arm keeps its last servo_cp, which came
// from a validated target and validated feedback.
//
// Threads: CycloneDDS's receive thread puts each valid measured_cp into a lock-free triple buffer
// (the newest always wins) and counts invalid ones with their arrival time; operating_state is one
// packed atomic word; the 1 kHz loop calls read_tool()/write_tool() (no allocation, no lock, no
// blocking: write_tool() pushes into a ring and posts a semaphore); a publisher thread of this
// object writes servo_cp and jaw/servo_jp. Times are CLOCK_MONOTONIC.

#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <semaphore>
#include <string>
#include <thread>

#include "core/spsc_ring.hpp"
#include "follower/endpoint.hpp"
#include "follower/follower_robot.hpp"
#include "link/crtk_topics.hpp"
#include "link/dds_transport.hpp"
#include "link/ros2_joint.hpp"

namespace openmaster::follower {

struct CrtkFigures {
  uint64_t servo_sent = 0;           // servo_cp written to DDS
  uint64_t jaw_sent = 0;             // jaw/servo_jp written
  uint64_t send_failures = 0;        // writes DDS refused
  uint64_t commands_dropped = 0;     // commands the publisher ring had no room for
  uint64_t commands_withheld = 0;    // write_tool() calls while faulted (nothing sent)
  uint64_t feedback_received = 0;    // measured_cp samples taken (valid, invalid, malformed)
  uint64_t feedback_invalid = 0;     // of which stamp 0 (CRTK invalid; never used)
  uint64_t feedback_malformed = 0;   // of which malformed (never used)
  uint64_t state_commands = 0;       // state_command strings sent
  double max_feedback_gap_ms = 0.0;  // longest gap between valid measured_cp seen by read_tool()
};

class CrtkRobot final : public FollowerRobot, public ToolEndpoint {
 public:
  // Throws (std::invalid_argument / core::ConfigError / std::runtime_error) naming the topic or
  // key. The participant must outlive the robot.
  CrtkRobot(link::DdsParticipant& participant, link::Side side, const CrtkConfig& config);
  ~CrtkRobot() override;
  CrtkRobot(const CrtkRobot&) = delete;
  CrtkRobot& operator=(const CrtkRobot&) = delete;

  // ToolEndpoint (RT-safe).
  [[nodiscard]] bool read_tool(ToolPose& measured) noexcept override;
  [[nodiscard]] bool write_tool(const ToolPose& servo, bool servo_valid, double jaw,
                                bool jaw_valid) noexcept override;

  // FollowerRobot: the arm takes no joint commands. read() is read_tool() with the arrival time
  // in stamp_ns (no joints); write() sends nothing.
  [[nodiscard]] bool read(FollowerFeedback& out) noexcept override;
  [[nodiscard]] bool write(const Fr3Vector& /*q*/, const Fr3Vector& /*qd*/) noexcept override {
    return true;
  }
  [[nodiscard]] EndpointFault endpoint_fault() const noexcept override { return fault_; }
  [[nodiscard]] int64_t fault_cause_ns() const noexcept override { return fault_cause_ns_; }
  [[nodiscard]] ToolEndpoint* tool_endpoint() noexcept override { return this; }

  // Setup time: sends `text` on state_command (false if DDS refused it).
  [[nodiscard]] bool send_state_command(const char* text);
  // Setup time: until the arm reports ENABLED and homed and a valid measured_cp has arrived,
  // sends "enable" (then "home" once enabled but not homed) every 0.5 s if enable_on_start, and
  // polls every 5 ms. False on timeout.
  [[nodiscard]] bool wait_until_ready(int64_t timeout_ns);
  // Setup time, on the thread that will run the 1 kHz loop, right before the arm starts: reads
  // until read_tool() succeeds (fresh pose, ready arm), every 1 ms.
  [[nodiscard]] bool prime(int64_t timeout_ns);
  // SCHED_FIFO priority of the publisher thread (setup time; 0 leaves it time-shared).
  [[nodiscard]] bool set_publisher_priority(int priority);
  // Stops the publisher thread, sending "disable" first if disable_on_exit (idempotent).
  void stop() noexcept;
  [[nodiscard]] CrtkFigures figures() const;
  [[nodiscard]] const std::string& servo_topic() const { return servo_->topic(); }
  [[nodiscard]] const std::string& feedback_topic() const { return measured_->topic(); }
  // The newest operating state reported (kDisabled before any), and whether it is ready.
  [[nodiscard]] link::CrtkState operating_state() const noexcept;
  [[nodiscard]] bool ready() const noexcept;
  // The newest measured jaw joint position, rad (NaN: none yet).
  [[nodiscard]] double measured_jaw_rad() const noexcept {
    return jaw_measured_rad_.load(std::memory_order_relaxed);
  }

 private:
  struct Command {
    link::CrtkPose pose;
    bool servo = false;
    double jaw_rad = 0.0;
    bool jaw = false;
  };
  void publisher_loop();
  // Operating state word: bit 0 received, bit 1 homed, bit 2 stamp valid, bits 4-5 state.
  static constexpr uint32_t kOpHave = 1, kOpHomed = 2, kOpStamp = 4;

  CrtkConfig cfg_;
  int64_t timeout_ns_ = 0;
  int publish_every_ = 1;
  std::unique_ptr<link::PoseWriter> servo_;
  std::unique_ptr<link::JointWriter> jaw_writer_;
  std::unique_ptr<link::StringStampedWriter> state_writer_;
  // Triple buffer of the newest valid measured_cp (as Ros2JointRobot's).
  static constexpr uint8_t kFresh = 4;
  std::array<link::CrtkPose, 3> buf_{};
  uint8_t back_ = 0;   // DDS thread
  uint8_t front_ = 2;  // 1 kHz thread
  std::atomic<uint8_t> middle_{1};
  std::atomic<uint64_t> invalid_count_{0};
  std::atomic<int64_t> invalid_last_ns_{0};
  std::atomic<bool> have_valid_{false};
  std::atomic<uint32_t> op_{0};
  std::atomic<int64_t> op_ns_{0};  // arrival of the newest operating_state
  std::atomic<double> jaw_measured_rad_;
  core::SpscRing<Command, 64> commands_;
  std::counting_semaphore<1024> pending_{0};
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> servo_sent_{0}, jaw_sent_{0}, failures_{0}, state_sent_{0};
  std::thread publisher_;
  // Readers last: their handlers use the buffers above.
  std::unique_ptr<link::PoseReader> measured_;
  std::unique_ptr<link::OperatingStateReader> op_reader_;
  std::unique_ptr<link::JointStateReader> jaw_reader_;

  // 1 kHz side.
  link::CrtkPose latest_;
  bool have_latest_ = false;
  uint64_t bad_seen_ = 0;       // invalid + malformed counted so far
  uint64_t invalid_seen_ = 0;   // of which invalid
  bool bad_ = false;            // an invalid/malformed sample is newer than the newest valid one
  int64_t bad_ns_ = 0;          // the first of them (the hold's cause)
  int64_t bad_last_ns_ = 0;     // the newest of them
  link::CrtkPose frozen_pose_;  // measured pose when it last changed
  core::Vec3 frozen_cmd_ = core::Vec3::Zero();  // servo_cp position at that time
  int64_t frozen_since_ns_ = 0;
  core::Vec3 sent_ = core::Vec3::Zero();  // last servo_cp position sent
  bool have_sent_ = false;
  EndpointFault fault_ = EndpointFault::kNoFeedback;
  int64_t fault_cause_ns_ = 0;
  static constexpr int kJawRefreshCycles = 10;
  double jaw_sent_rad_ = std::numeric_limits<double>::quiet_NaN();  // last jaw sent, rad
  int jaw_age_ = 0;                                                 // commands since then
  uint64_t writes_ = 0;
  uint64_t withheld_ = 0;
  uint64_t dropped_ = 0;
  double max_gap_ms_ = 0.0;
  bool stopped_ = false;
};

}  // namespace openmaster::follower
