#include "follower/ros2_joint_robot.hpp"

#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

namespace openmaster::follower {

namespace {
int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

link::JointMessageType message_type(JointCommandType t) {
  switch (t) {
    case JointCommandType::kJointState:
      return link::JointMessageType::kJointState;
    case JointCommandType::kFloat64MultiArray:
      return link::JointMessageType::kFloat64MultiArray;
    case JointCommandType::kJointTrajectory:
      return link::JointMessageType::kJointTrajectory;
  }
  return link::JointMessageType::kJointState;
}
}  // namespace

Ros2JointRobot::Ros2JointRobot(link::DdsParticipant& participant, link::Side side,
                               const Ros2JointConfig& config)
    : cfg_(config), jaw_measured_rad_(std::numeric_limits<double>::quiet_NaN()) {
  validate(cfg_, "follower config");
  const bool right = side == link::Side::kRight;
  std::vector<std::string> names = cfg_.joint_names;
  has_jaw_ = !cfg_.jaw_joint.empty();
  if (has_jaw_) names.push_back(cfg_.jaw_joint);
  n_ = names.size();
  timeout_ns_ = std::llround(cfg_.feedback_timeout_s * 1e9);
  publish_every_ = std::max(1, static_cast<int>(std::lround(1000.0 / cfg_.publish_rate_hz)));
  const link::Ros2Qos qos{.reliable = cfg_.reliable, .depth = cfg_.history_depth};
  writer_ = std::make_unique<link::JointWriter>(
      participant, topic_for_side(cfg_.command_topic, right), message_type(cfg_.command_type),
      names, qos, static_cast<double>(publish_every_) * 1e-3);
  publisher_ = std::thread([this] { publisher_loop(); });
  try {
    reader_ = std::make_unique<link::JointStateReader>(
        participant, topic_for_side(cfg_.feedback_topic, right), names,
        /*required=*/cfg_.joint_names.size(), qos, [this](const link::JointSample& s) {
          if (!s.ok()) {
            malformed_last_ns_.store(s.receive_ns, std::memory_order_relaxed);
            malformed_count_.fetch_add(1, std::memory_order_release);
            return;
          }
          buf_[back_] = s;
          back_ =
              middle_.exchange(static_cast<uint8_t>(back_ | kFresh), std::memory_order_acq_rel) &
              3U;
          have_valid_.store(true, std::memory_order_release);
        });
  } catch (...) {
    stop();
    throw;
  }
}

Ros2JointRobot::~Ros2JointRobot() {
  reader_.reset();  // no handler call after this
  stop();
}

void Ros2JointRobot::stop() noexcept {
  stop_.store(true, std::memory_order_release);
  pending_.release();
  if (publisher_.joinable()) publisher_.join();
}

bool Ros2JointRobot::wait_for_feedback(int64_t timeout_ns) const {
  const int64_t deadline = monotonic_ns() + timeout_ns;
  while (!have_valid_.load(std::memory_order_acquire)) {
    if (monotonic_ns() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

bool Ros2JointRobot::prime(int64_t timeout_ns) {
  const int64_t deadline = monotonic_ns() + timeout_ns;
  FollowerFeedback fb;
  while (!read(fb)) {
    if (monotonic_ns() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  max_gap_ms_ = 0.0;  // the figures start with the arm, not with setup
  return true;
}

bool Ros2JointRobot::set_publisher_priority(int priority) {
  if (priority <= 0 || !publisher_.joinable()) return true;
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(publisher_.native_handle(), SCHED_FIFO, &sp) == 0;
}

bool Ros2JointRobot::read(FollowerFeedback& out) noexcept {
  const int64_t now = monotonic_ns();
  if ((middle_.load(std::memory_order_acquire) & kFresh) != 0) {
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & 3U;
    const link::JointSample& s = buf_[front_];
    if (have_latest_) {
      max_gap_ms_ =
          std::max(max_gap_ms_, static_cast<double>(s.receive_ns - latest_.receive_ns) * 1e-6);
    }
    latest_ = s;
    have_latest_ = true;
  }
  // Malformed samples since the last read, or one newer than the newest valid sample.
  const uint64_t bad_count = malformed_count_.load(std::memory_order_acquire);
  const int64_t bad_ns = malformed_last_ns_.load(std::memory_order_relaxed);
  const bool bad_now = bad_count != malformed_seen_;
  malformed_seen_ = bad_count;
  const bool was_malformed = malformed_;
  malformed_ = bad_now || (malformed_ && (!have_latest_ || bad_ns >= latest_.receive_ns));
  if (malformed_ && !was_malformed) malformed_ns_ = bad_ns;
  if (have_latest_) {
    for (int j = 0; j < kFr3Joints; ++j) {
      out.q_rad[j] = latest_.position[static_cast<std::size_t>(j)];
      out.qd_rad_s[j] = latest_.velocity[static_cast<std::size_t>(j)];
    }
    out.stamp_ns = latest_.receive_ns;
    out.fault = false;
    if (has_jaw_ && latest_.present[7]) jaw_measured_rad_ = latest_.position[7];
  }
  // Frozen-feedback reference: the joints and the command when the reported joints last changed
  // (or when there was no command to compare with).
  if (have_latest_ && (!have_sent_ || out.q_rad != frozen_q_)) {
    frozen_q_ = out.q_rad;
    frozen_cmd_ = have_sent_ ? q_sent_ : out.q_rad;
    frozen_since_ns_ = latest_.receive_ns;
  }
  EndpointFault f = EndpointFault::kNone;
  int64_t cause = 0;
  if (malformed_) {
    f = EndpointFault::kFeedbackMalformed;
    cause = malformed_ns_;
  } else if (!have_latest_) {
    f = EndpointFault::kNoFeedback;
  } else if (now - latest_.receive_ns > timeout_ns_) {
    f = EndpointFault::kFeedbackStale;
    cause = latest_.receive_ns;
  } else if (have_sent_ && now - frozen_since_ns_ > timeout_ns_ &&
             (q_sent_ - frozen_cmd_).cwiseAbs().maxCoeff() > cfg_.frozen_command_rad) {
    f = EndpointFault::kFeedbackFrozen;
    cause = frozen_since_ns_;
    have_sent_ = false;  // as for a divergence: re-baselined from the next command
  } else if (have_sent_) {
    const double div = (out.q_rad - q_sent_).cwiseAbs().maxCoeff();
    if (div > cfg_.divergence_max_rad) {
      f = EndpointFault::kDiverged;
      diverged_ns_ = now;
      cause = diverged_ns_;
      // The arm did not follow: it holds (the adapter latches the fault until a release and a
      // new engagement). The baseline is re-taken from the next command, which the controller
      // makes from the measured joints once reads succeed again.
      have_sent_ = false;
    } else if (fault_ == EndpointFault::kNone) {
      max_div_ = std::max(max_div_, div);
    }
  }
  // A fault keeps the time its cause arose while it lasts.
  if (f != fault_ || f == EndpointFault::kNone) fault_cause_ns_ = cause;
  fault_ = f;
  return f == EndpointFault::kNone;
}

bool Ros2JointRobot::write(const Fr3Vector& q_cmd_rad, const Fr3Vector& qd_cmd_rad_s) noexcept {
  if (fault_ != EndpointFault::kNone) {
    ++withheld_;
    return true;  // the arm already holds; the robot keeps the last validated command
  }
  if (writes_++ % static_cast<uint64_t>(publish_every_) != 0) return true;
  Command c;
  for (int j = 0; j < kFr3Joints; ++j) {
    c.q[static_cast<std::size_t>(j)] = q_cmd_rad[j];
    c.qd[static_cast<std::size_t>(j)] = qd_cmd_rad_s[j];
  }
  if (has_jaw_) {
    const double jaw = std::clamp(jaw_, 0.0, 1.0);
    c.q[7] = cfg_.jaw_open_rad + jaw * (cfg_.jaw_closed_rad - cfg_.jaw_open_rad);
    c.qd[7] = 0.0;
  }
  c.stamp_ns = monotonic_ns();
  q_sent_ = q_cmd_rad;
  have_sent_ = true;
  if (!commands_.try_push(c)) {
    ++dropped_;
    return true;
  }
  pending_.release();
  return true;
}

void Ros2JointRobot::publisher_loop() {
  Command c;
  Command newest;
  while (!stop_.load(std::memory_order_acquire)) {
    if (!pending_.try_acquire_for(std::chrono::milliseconds(50))) continue;
    bool any = false;
    while (commands_.try_pop(c)) {
      newest = c;
      any = true;
    }
    if (!any) continue;
    const std::span<const double> q(newest.q.data(), n_);
    const std::span<const double> qd = cfg_.send_velocity
                                           ? std::span<const double>(newest.qd.data(), n_)
                                           : std::span<const double>();
    if (writer_->publish(q, qd, link::ros_time_from_steady_ns(newest.stamp_ns))) {
      sent_.fetch_add(1, std::memory_order_relaxed);
    } else {
      failures_.fetch_add(1, std::memory_order_relaxed);
    }
  }
}

Ros2JointFigures Ros2JointRobot::figures() const {
  Ros2JointFigures f;
  f.commands_sent = sent_.load();
  f.command_failures = failures_.load();
  f.commands_dropped = dropped_;
  f.commands_withheld = withheld_;
  f.feedback_received = reader_ ? reader_->received() : 0;
  f.feedback_malformed = reader_ ? reader_->malformed() : 0;
  f.max_feedback_gap_ms = max_gap_ms_;
  f.max_divergence_rad = max_div_;
  return f;
}

}  // namespace openmaster::follower
