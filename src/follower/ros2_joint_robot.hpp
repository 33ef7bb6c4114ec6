#pragma once
// The ros2_joint endpoint of one arm (follower/endpoint.hpp): a FollowerRobot whose joints live
// in another process — a robot (ros2_control, franka_ros2), a simulator (Isaac Sim's ROS 2
// joint-command graph) or `openmaster robot-sim --endpoint ros2_joint`.
//
//   out: each write() (1 kHz, decimated to publish_rate_hz) becomes one command on
//        command_topic: the 7 joint targets (and velocities) plus the jaw joint, as
//        sensor_msgs/JointState, std_msgs/Float64MultiArray or trajectory_msgs/JointTrajectory;
//   in:  sensor_msgs/JointState on feedback_topic, matched by name (link::JointStateReader).
//
// read() gives the newest valid feedback and fails (the arm holds, FollowerArm) when:
//   no valid feedback yet (kNoFeedback); the newest valid one is older than feedback_timeout_s
//   (kFeedbackStale); the newest sample was malformed (kFeedbackMalformed: a missing name, NaN,
//   wrong lengths — the sample is never used); the reported joints stay bit-identical for
//   feedback_timeout_s while the command moves more than frozen_command_rad (kFeedbackFrozen:
//   a frozen arm or driver still publishing); a measured joint is farther than
//   divergence_max_rad from the last command sent (kDiverged: a frozen or blocked arm; one
//   failed read — the adapter latches the hold — after which the divergence is measured from the
//   next command, made from the measured joints).
// While read() fails, write() sends nothing (the robot keeps the last command it got, which was
// computed from validated feedback): no command is ever made from unvalidated feedback.
//
// Threads: CycloneDDS's receive thread puts each valid sample into a lock-free triple buffer
// (the newest always wins: a stalled loop never reads an old sample as the newest) and counts
// malformed ones with their arrival time; the 1 kHz loop calls read()/write() (no allocation,
// no lock, no blocking: write() pushes into a ring and posts a semaphore); a publisher thread of
// this object writes the commands to DDS.
// Times are CLOCK_MONOTONIC (core::SteadyClock).

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <semaphore>
#include <string>
#include <thread>

#include "core/spsc_ring.hpp"
#include "follower/endpoint.hpp"
#include "follower/follower_robot.hpp"
#include "link/dds_transport.hpp"
#include "link/messages.hpp"
#include "link/ros2_joint.hpp"

namespace openmaster::follower {

struct Ros2JointFigures {
  uint64_t commands_sent = 0;        // commands written to DDS
  uint64_t command_failures = 0;     // writes DDS refused
  uint64_t commands_dropped = 0;     // commands the publisher ring had no room for
  uint64_t commands_withheld = 0;    // write() calls while faulted (nothing sent)
  uint64_t feedback_received = 0;    // JointState samples taken
  uint64_t feedback_malformed = 0;   // of which malformed (never used)
  double max_feedback_gap_ms = 0.0;  // longest gap between valid feedback samples seen by read()
  double max_divergence_rad = 0.0;   // largest |measured − commanded| seen while not faulted
};

class Ros2JointRobot final : public FollowerRobot {
 public:
  // Throws (std::invalid_argument / core::ConfigError / std::runtime_error) naming the topic or
  // key. The participant must outlive the robot.
  Ros2JointRobot(link::DdsParticipant& participant, link::Side side, const Ros2JointConfig& config);
  ~Ros2JointRobot() override;
  Ros2JointRobot(const Ros2JointRobot&) = delete;
  Ros2JointRobot& operator=(const Ros2JointRobot&) = delete;

  [[nodiscard]] bool read(FollowerFeedback& out) noexcept override;
  [[nodiscard]] bool write(const Fr3Vector& q_cmd_rad,
                           const Fr3Vector& qd_cmd_rad_s) noexcept override;
  void set_jaw(double jaw) noexcept override { jaw_ = jaw; }
  [[nodiscard]] EndpointFault endpoint_fault() const noexcept override { return fault_; }
  [[nodiscard]] int64_t fault_cause_ns() const noexcept override { return fault_cause_ns_; }

  // Setup time: waits until a valid feedback sample has arrived (polls every 5 ms).
  [[nodiscard]] bool wait_for_feedback(int64_t timeout_ns) const;
  // Setup time, on the thread that will run the 1 kHz loop, right before the arm starts: reads
  // (draining what queued up during setup) until the feedback is fresh, every 1 ms.
  [[nodiscard]] bool prime(int64_t timeout_ns);
  // SCHED_FIFO priority of the publisher thread (setup time; 0 leaves it time-shared). False if
  // the system refused it.
  [[nodiscard]] bool set_publisher_priority(int priority);
  // Stops the publisher thread (idempotent; the destructor calls it).
  void stop() noexcept;
  [[nodiscard]] Ros2JointFigures figures() const;
  [[nodiscard]] const std::string& command_topic() const { return writer_->topic(); }
  [[nodiscard]] const std::string& feedback_topic() const { return reader_->topic(); }
  // The newest measured jaw joint position, rad (NaN: the feedback carries no jaw).
  [[nodiscard]] double measured_jaw_rad() const noexcept { return jaw_measured_rad_; }

 private:
  struct Command {
    std::array<double, link::kMaxJoints> q{};
    std::array<double, link::kMaxJoints> qd{};
    int64_t stamp_ns = 0;
  };
  void publisher_loop();

  Ros2JointConfig cfg_;
  std::size_t n_ = 7;  // joints in a command (7 + jaw)
  bool has_jaw_ = false;
  int64_t timeout_ns_ = 0;
  int publish_every_ = 1;
  std::unique_ptr<link::JointWriter> writer_;
  // Triple buffer of the newest valid sample: the producer fills buf_[back_] and swaps it into
  // middle_ (index | kFresh); the consumer swaps middle_ with front_ when kFresh is set.
  static constexpr uint8_t kFresh = 4;
  std::array<link::JointSample, 3> buf_{};
  uint8_t back_ = 0;   // DDS thread
  uint8_t front_ = 2;  // 1 kHz thread
  std::atomic<uint8_t> middle_{1};
  std::atomic<uint64_t> malformed_count_{0};
  std::atomic<int64_t> malformed_last_ns_{0};
  uint64_t malformed_seen_ = 0;  // 1 kHz side
  core::SpscRing<Command, 64> commands_;
  std::counting_semaphore<1024> pending_{0};
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> sent_{0}, failures_{0};
  std::atomic<bool> have_valid_{false};
  std::thread publisher_;
  std::unique_ptr<link::JointStateReader> reader_;  // last: its handler uses the rings

  // 1 kHz side.
  link::JointSample latest_;  // newest valid sample
  bool have_latest_ = false;
  bool malformed_ = false;  // a malformed sample is newer than the newest valid one
  int64_t malformed_ns_ = 0;
  Fr3Vector q_sent_ = Fr3Vector::Zero();
  bool have_sent_ = false;
  int64_t diverged_ns_ = 0;
  Fr3Vector frozen_q_ = Fr3Vector::Zero();    // reported joints when they last changed
  Fr3Vector frozen_cmd_ = Fr3Vector::Zero();  // the command at that time
  int64_t frozen_since_ns_ = 0;               // arrival of the sample that last changed them
  EndpointFault fault_ = EndpointFault::kNoFeedback;
  int64_t fault_cause_ns_ = 0;
  double jaw_ = 0.0;
  double jaw_measured_rad_;
  uint64_t writes_ = 0;
  uint64_t withheld_ = 0;
  uint64_t dropped_ = 0;
  double max_gap_ms_ = 0.0;
  double max_div_ = 0.0;
};

}  // namespace openmaster::follower
