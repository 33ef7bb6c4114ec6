#include "follower/crtk_robot.hpp"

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

bool same_pose(const link::CrtkPose& a, const link::CrtkPose& b) {
  return a.position_m == b.position_m && a.orientation_xyzw == b.orientation_xyzw;
}

core::Vec3 position(const link::CrtkPose& p) {
  return {p.position_m[0], p.position_m[1], p.position_m[2]};
}
}  // namespace

CrtkRobot::CrtkRobot(link::DdsParticipant& participant, link::Side side, const CrtkConfig& config)
    : cfg_(config), jaw_measured_rad_(std::numeric_limits<double>::quiet_NaN()) {
  validate(cfg_, "follower config");
  const bool right = side == link::Side::kRight;
  timeout_ns_ = std::llround(cfg_.feedback_timeout_s * 1e9);
  publish_every_ = std::max(1, static_cast<int>(std::lround(1000.0 / cfg_.publish_rate_hz)));
  const link::Ros2Qos qos{.reliable = cfg_.reliable, .depth = cfg_.history_depth};
  servo_ = std::make_unique<link::PoseWriter>(participant, crtk_topic(cfg_, right, cfg_.servo_cp),
                                              topic_for_side(cfg_.frame_id, right), qos);
  jaw_writer_ = std::make_unique<link::JointWriter>(
      participant, crtk_topic(cfg_, right, cfg_.jaw_servo_jp), link::JointMessageType::kJointState,
      std::vector<std::string>{cfg_.jaw_joint}, qos);
  state_writer_ = std::make_unique<link::StringStampedWriter>(
      participant, crtk_topic(cfg_, right, cfg_.state_command), qos);
  publisher_ = std::thread([this] { publisher_loop(); });
  try {
    measured_ = std::make_unique<link::PoseReader>(
        participant, crtk_topic(cfg_, right, cfg_.measured_cp), qos,
        [this](const link::CrtkPose& p) {
          if (!p.valid) {  // CRTK invalid data (stamp 0): counted, never used
            invalid_last_ns_.store(p.receive_ns, std::memory_order_relaxed);
            invalid_count_.fetch_add(1, std::memory_order_release);
            return;
          }
          buf_[back_] = p;
          back_ =
              middle_.exchange(static_cast<uint8_t>(back_ | kFresh), std::memory_order_acq_rel) &
              3U;
          have_valid_.store(true, std::memory_order_release);
        });
    op_reader_ = std::make_unique<link::OperatingStateReader>(
        participant, crtk_topic(cfg_, right, cfg_.operating_state), qos,
        [this](const link::CrtkOperating& s) {
          uint32_t w = kOpHave | (static_cast<uint32_t>(s.state) << 4);
          if (s.is_homed) w |= kOpHomed;
          if (s.stamp_ros_ns != 0) w |= kOpStamp;
          op_ns_.store(s.receive_ns, std::memory_order_relaxed);
          op_.store(w, std::memory_order_release);
        });
    jaw_reader_ = std::make_unique<link::JointStateReader>(
        participant, crtk_topic(cfg_, right, cfg_.jaw_measured_js),
        std::vector<std::string>{cfg_.jaw_joint}, 1, qos, [this](const link::JointSample& s) {
          if (s.ok() && s.stamp_ros_ns != 0) {
            jaw_measured_rad_.store(s.position[0], std::memory_order_relaxed);
          }
        });
  } catch (...) {
    stop();
    throw;
  }
}

CrtkRobot::~CrtkRobot() {
  stop();
  measured_.reset();  // no handler call after these
  op_reader_.reset();
  jaw_reader_.reset();
}

void CrtkRobot::stop() noexcept {
  if (!stopped_ && cfg_.disable_on_exit && state_writer_) (void)send_state_command("disable");
  stopped_ = true;
  stop_.store(true, std::memory_order_release);
  pending_.release();
  if (publisher_.joinable()) publisher_.join();
}

bool CrtkRobot::send_state_command(const char* text) {
  const bool ok = state_writer_->publish(text, link::ros_time_from_steady_ns(monotonic_ns()));
  if (ok) state_sent_.fetch_add(1, std::memory_order_relaxed);
  return ok;
}

link::CrtkState CrtkRobot::operating_state() const noexcept {
  return static_cast<link::CrtkState>((op_.load(std::memory_order_acquire) >> 4) & 3U);
}

bool CrtkRobot::ready() const noexcept {
  const uint32_t w = op_.load(std::memory_order_acquire);
  const auto state = static_cast<link::CrtkState>((w >> 4) & 3U);
  return (w & kOpHave) != 0 && (w & kOpStamp) != 0 && (w & kOpHomed) != 0 &&
         state == link::CrtkState::kEnabled;
}

bool CrtkRobot::wait_until_ready(int64_t timeout_ns) {
  const int64_t start = monotonic_ns();
  int64_t next_command = start;
  while (!(ready() && have_valid_.load(std::memory_order_acquire))) {
    const int64_t now = monotonic_ns();
    if (now - start >= timeout_ns) return false;
    if (cfg_.enable_on_start && now >= next_command) {
      const uint32_t w = op_.load(std::memory_order_acquire);
      const bool enabled = operating_state() == link::CrtkState::kEnabled && (w & kOpHave) != 0;
      if (!enabled) {
        (void)send_state_command("enable");
      } else if ((w & kOpHomed) == 0) {
        (void)send_state_command("home");
      }
      next_command = now + 500'000'000;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

bool CrtkRobot::prime(int64_t timeout_ns) {
  const int64_t deadline = monotonic_ns() + timeout_ns;
  ToolPose p;
  while (!read_tool(p)) {
    if (monotonic_ns() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  max_gap_ms_ = 0.0;  // the figures start with the arm, not with setup
  return true;
}

bool CrtkRobot::set_publisher_priority(int priority) {
  if (priority <= 0 || !publisher_.joinable()) return true;
  sched_param sp{};
  sp.sched_priority = priority;
  return pthread_setschedparam(publisher_.native_handle(), SCHED_FIFO, &sp) == 0;
}

bool CrtkRobot::read(FollowerFeedback& out) noexcept {
  ToolPose p;
  const bool ok = read_tool(p);
  out.stamp_ns = p.stamp_ns;
  out.fault = false;
  return ok;
}

bool CrtkRobot::read_tool(ToolPose& out) noexcept {
  const int64_t now = monotonic_ns();
  if ((middle_.load(std::memory_order_acquire) & kFresh) != 0) {
    front_ = middle_.exchange(front_, std::memory_order_acq_rel) & 3U;
    const link::CrtkPose& s = buf_[front_];
    if (have_latest_) {
      max_gap_ms_ =
          std::max(max_gap_ms_, static_cast<double>(s.receive_ns - latest_.receive_ns) * 1e-6);
    }
    latest_ = s;
    have_latest_ = true;
  }
  // Invalid (stamp 0) or malformed samples since the last read, or one newer than the newest
  // valid sample (a malformed sample's arrival is taken as the read that saw it).
  const uint64_t invalid = invalid_count_.load(std::memory_order_acquire);
  const uint64_t bad_count = invalid + measured_->malformed();
  if (bad_count != bad_seen_) {
    const int64_t at =
        invalid != invalid_seen_ ? invalid_last_ns_.load(std::memory_order_relaxed) : now;
    if (!bad_) bad_ns_ = at;
    bad_last_ns_ = std::max(at, bad_last_ns_);
    bad_ = true;
  } else if (bad_ && have_latest_ && latest_.receive_ns > bad_last_ns_) {
    bad_ = false;
  }
  bad_seen_ = bad_count;
  invalid_seen_ = invalid;
  if (have_latest_) {
    out.stamp_ns = latest_.receive_ns;
    out.p_PI_m = position(latest_);
    out.R_PS = core::Quat(latest_.orientation_xyzw[3], latest_.orientation_xyzw[0],
                          latest_.orientation_xyzw[1], latest_.orientation_xyzw[2])
                   .normalized();
  }
  // Frozen-feedback reference: the pose and the command when the measured pose last changed.
  if (have_latest_ && (!have_sent_ || !same_pose(latest_, frozen_pose_))) {
    frozen_pose_ = latest_;
    frozen_cmd_ = have_sent_ ? sent_ : position(latest_);
    frozen_since_ns_ = latest_.receive_ns;
  }
  const uint32_t op = op_.load(std::memory_order_acquire);
  const bool op_fault = (op & kOpHave) != 0 &&
                        static_cast<link::CrtkState>((op >> 4) & 3U) == link::CrtkState::kFault;
  EndpointFault f = EndpointFault::kNone;
  int64_t cause = 0;
  if (op_fault) {
    f = EndpointFault::kRobotFault;
    cause = op_ns_.load(std::memory_order_relaxed);
  } else if (bad_) {
    f = EndpointFault::kFeedbackMalformed;
    cause = bad_ns_;
  } else if (!have_latest_) {
    f = EndpointFault::kNoFeedback;
  } else if (now - latest_.receive_ns > timeout_ns_) {
    f = EndpointFault::kFeedbackStale;
    cause = latest_.receive_ns;
  } else if (!ready()) {
    f = EndpointFault::kRobotNotReady;
    cause = (op & kOpHave) != 0 ? op_ns_.load(std::memory_order_relaxed) : 0;
  } else if (have_sent_ && now - frozen_since_ns_ > timeout_ns_ &&
             (sent_ - frozen_cmd_).norm() > cfg_.frozen_command_m) {
    f = EndpointFault::kFeedbackFrozen;
    cause = frozen_since_ns_;
    have_sent_ = false;  // re-baselined from the next command
  }
  // A fault keeps the time its cause arose while it lasts.
  if (f != fault_ || f == EndpointFault::kNone) fault_cause_ns_ = cause;
  fault_ = f;
  return f == EndpointFault::kNone;
}

bool CrtkRobot::write_tool(const ToolPose& servo, bool servo_valid, double jaw,
                           bool jaw_valid) noexcept {
  if (fault_ != EndpointFault::kNone) {
    ++withheld_;
    return true;  // the arm holds; it keeps the last servo_cp, made from validated feedback
  }
  const bool finite =
      servo.p_PI_m.allFinite() && servo.R_PS.coeffs().allFinite() && servo.R_PS.norm() > 0.5;
  servo_valid = servo_valid && finite;
  jaw_valid = jaw_valid && std::isfinite(jaw);
  if (!servo_valid && !jaw_valid) return true;
  if (writes_++ % static_cast<uint64_t>(publish_every_) != 0) return true;
  Command c;
  if (servo_valid) {
    const core::Quat q = servo.R_PS.normalized();
    c.servo = true;
    c.pose.stamp_ros_ns = link::ros_time_from_steady_ns(monotonic_ns());
    if (c.pose.stamp_ros_ns == 0) c.pose.stamp_ros_ns = 1;  // 0 would mark it invalid
    c.pose.position_m = {servo.p_PI_m.x(), servo.p_PI_m.y(), servo.p_PI_m.z()};
    c.pose.orientation_xyzw = {q.x(), q.y(), q.z(), q.w()};
    c.pose.valid = true;
    sent_ = servo.p_PI_m;
    have_sent_ = true;
  }
  if (jaw_valid) {
    // The jaw when it changes, and at least every kJawRefreshCycles commands.
    const double jaw_rad =
        cfg_.jaw_open_rad + std::clamp(jaw, 0.0, 1.0) * (cfg_.jaw_closed_rad - cfg_.jaw_open_rad);
    if (jaw_rad != jaw_sent_rad_ || ++jaw_age_ >= kJawRefreshCycles) {
      c.jaw = true;
      c.jaw_rad = jaw_rad;
      jaw_sent_rad_ = jaw_rad;
      jaw_age_ = 0;
    }
  }
  if (!c.servo && !c.jaw) return true;
  if (!commands_.try_push(c)) {
    ++dropped_;
    return true;
  }
  pending_.release();
  return true;
}

void CrtkRobot::publisher_loop() {
  Command c;
  while (!stop_.load(std::memory_order_acquire)) {
    if (!pending_.try_acquire_for(std::chrono::milliseconds(50))) continue;
    // The newest pose and the newest jaw queued (a busy machine coalesces).
    Command servo, jaw;
    while (commands_.try_pop(c)) {
      if (c.servo) servo = c;
      if (c.jaw) jaw = c;
    }
    if (servo.servo) {
      (servo_->publish(servo.pose) ? servo_sent_ : failures_).fetch_add(1);
    }
    if (jaw.jaw) {
      const int64_t stamp = link::ros_time_from_steady_ns(monotonic_ns());
      (jaw_writer_->publish(std::span<const double>(&jaw.jaw_rad, 1), {}, stamp) ? jaw_sent_
                                                                                 : failures_)
          .fetch_add(1);
    }
  }
}

CrtkFigures CrtkRobot::figures() const {
  CrtkFigures f;
  f.servo_sent = servo_sent_.load();
  f.jaw_sent = jaw_sent_.load();
  f.send_failures = failures_.load();
  f.commands_dropped = dropped_;
  f.commands_withheld = withheld_;
  f.feedback_received = measured_ ? measured_->received() : 0;
  f.feedback_invalid = invalid_count_.load();
  f.feedback_malformed = measured_ ? measured_->malformed() : 0;
  f.state_commands = state_sent_.load();
  f.max_feedback_gap_ms = max_gap_ms_;
  return f;
}

}  // namespace openmaster::follower
