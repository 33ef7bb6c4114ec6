#include "calibration/session.hpp"

#include <fcntl.h>
#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>

#include "core/config.hpp"

namespace openmaster::calibration {

const char* action_name(Action a) {
  switch (a) {
    case Action::kHoldWrist:
      return "hold_wrist";
    case Action::kReleaseAll:
      return "release_all";
    case Action::kAttachLoad:
      return "attach_load";
    case Action::kRemoveLoad:
      return "remove_load";
    case Action::kGraspOpen:
      return "grasp_open";
    case Action::kGraspClosed:
      return "grasp_closed";
    case Action::kPressPedal:
      return "press_pedal";
    case Action::kReleasePedal:
      return "release_pedal";
    case Action::kGuideArm:
      return "guide_arm";
  }
  return "?";
}

Session::Session(Rig rig, const leader::LeaderConfig& config, const SafetyLimits& limits,
                 const std::string& base_dir)
    : rig_(std::move(rig)), config_(config), limits_(limits) {
  if (!rig_.tick || !rig_.now_ns) throw std::invalid_argument("calibration: rig without a tick");
  if (!(rig_.period_s > 0.0 && rig_.period_s < 0.1)) {
    throw std::invalid_argument(
        fmt::format("calibration: period_s {} not in (0, 0.1) s", rig_.period_s));
  }
  if (!(limits_.wrist_current_limit_a > 0.0 && limits_.wrist_current_limit_a <= 1.5)) {
    throw std::invalid_argument(fmt::format(
        "calibration: wrist current limit {} A outside (0, 1.5] A", limits_.wrist_current_limit_a));
  }
  if (rig_.arm != nullptr) model_ = std::make_unique<leader::ConsoleModel>(config_.model, base_dir);
  t0_ns_ = rig_.now_ns();
  read_all();
  // An unpowered arm falls: from the start the arm is held where it is.
  if (rig_.arm != nullptr && arm_fb_.stamp_ns >= 0) hold_arm_here();
}

Session::~Session() { stop(); }

void Session::set_wrist_current(int axis, double current_a) {
  if (axis < 0 || axis > 1) abort(fmt::format("wrist axis {} does not exist", axis));
  if (!std::isfinite(current_a) || std::abs(current_a) > limits_.wrist_current_limit_a + 1e-9) {
    abort(fmt::format("refused wrist current {:.3f} A on q{} (limit {:.2f} A)", current_a, axis + 7,
                      limits_.wrist_current_limit_a));
  }
  if (rig_.wrist[static_cast<std::size_t>(axis)] == nullptr) abort("wrist motor not available");
  wrist_cmd_[static_cast<std::size_t>(axis)] = current_a;
}

void Session::hold_arm(const devices::ArmVector& q_des) {
  if (rig_.arm == nullptr) return;
  if (!within_joint_limits(q_des)) abort("arm hold posture outside the joint limits");
  q_des_ = q_des;
  v_des_.fill(0.0);
  kp_ = limits_.hold_kp_nm_per_rad;
  kd_ = limits_.hold_kd_nm_s_per_rad;
  arm_mode_ = ArmMode::kHold;
}

void Session::hold_arm_here() { hold_arm(arm_fb_.q_rad); }

void Session::release_arm() { arm_mode_ = ArmMode::kOff; }

void Session::float_arm() {
  if (rig_.arm == nullptr) return;
  v_des_.fill(0.0);
  kp_.fill(0.0);
  // The hold's damping, not Eq. 1's B: an arm let go before it is calibrated sinks slowly.
  kd_ = limits_.hold_kd_nm_s_per_rad;
  arm_mode_ = ArmMode::kFloat;
}

void Session::hold_wrist(bool on) {
  wrist_hold_ = on;
  wrist_ref_ = wrist_q();
  if (!on) wrist_cmd_ = {0.0, 0.0};
}

void Session::track_arm(const devices::ArmVector& q_des, const devices::ArmVector& v_des,
                        const devices::ArmVector& kp, const devices::ArmVector& kd) {
  if (rig_.arm == nullptr) abort("arm not available");
  if (!within_joint_limits(q_des)) abort("arm target outside the joint limits");
  for (std::size_t j = 0; j < 6; ++j) {
    if (std::abs(v_des[j]) > limits_.arm_velocity_limit_rad_s) {
      abort(
          fmt::format("arm target velocity {:.2f} rad/s on J{} above the limit", v_des[j], j + 1));
    }
  }
  q_des_ = q_des;
  v_des_ = v_des;
  kp_ = kp;
  kd_ = kd;
  arm_mode_ = ArmMode::kTrack;
}

std::array<double, 2> Session::wrist_q() const {
  std::array<double, 2> q{};
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& ax = config_.wrist.axes[k];
    q[k] = ax.sign * (wrist_fb_[k].angle_rad - ax.zero_offset_rad);
  }
  return q;
}

devices::ArmVector Session::model_gravity(const devices::ArmVector& q, bool scaled) {
  return model_gravity(q, wrist_q(), scaled);
}

devices::ArmVector Session::model_gravity(const devices::ArmVector& q,
                                          const std::array<double, 2>& qw, bool scaled) {
  devices::ArmVector g{};
  if (!model_) return g;
  leader::ConsoleVector qc = leader::ConsoleVector::Zero();
  for (int j = 0; j < 6; ++j) qc[j] = q[static_cast<std::size_t>(j)];
  qc[6] = qw[0];
  qc[7] = qw[1];
  if (!model_->gravity(qc, g)) return devices::ArmVector{};
  if (scaled) {
    for (std::size_t j = 0; j < 6; ++j) {
      g[j] = config_.arm.gravity_scale[j] * g[j] + config_.arm.bias_torque_nm[j];
    }
  }
  return g;
}

bool Session::within_joint_limits(const devices::ArmVector& q) const {
  if (!model_) return true;
  for (int j = 0; j < 6; ++j) {
    const auto& jt = model_->chain().joint(j);
    const double m = limits_.joint_limit_margin_rad;
    const double v = q[static_cast<std::size_t>(j)];
    if (!std::isfinite(v) || v < jt.lower + m || v > jt.upper - m) return false;
  }
  return true;
}

double Session::time_s() const { return 1e-9 * static_cast<double>(rig_.now_ns() - t0_ns_); }

void Session::step() {
  if (rig_.cancel != nullptr && rig_.cancel->load()) abort("interrupted");
  if (wrist_hold_) {
    const auto q = wrist_q();
    for (std::size_t k = 0; k < 2; ++k) {
      const double sign = config_.wrist.axes[k].sign;
      const double i = 3.0 * (wrist_ref_[k] - q[k]) - 0.2 * sign * wrist_fb_[k].velocity_rad_s;
      wrist_cmd_[k] = sign * std::clamp(i, -1.0, 1.0);
    }
  }
  for (std::size_t k = 0; k < 2; ++k) {
    if (rig_.wrist[k] != nullptr && !rig_.wrist[k]->write_current(wrist_cmd_[k])) {
      abort(fmt::format("wrist q{} did not accept a command ({})", k + 7,
                        rig_.wrist[k]->fault().what));
    }
  }
  if (rig_.arm != nullptr) {
    devices::MitCommand cmd;
    arm_tau_.fill(0.0);
    if (arm_mode_ == ArmMode::kFloat) q_des_ = arm_fb_.q_rad;  // no hold: gravity at q
    if (arm_mode_ != ArmMode::kOff) {
      const auto ff = model_gravity(q_des_, true);
      for (std::size_t j = 0; j < 6; ++j) {
        cmd.p_des_rad[j] = q_des_[j];
        cmd.v_des_rad_s[j] = v_des_[j];
        cmd.kp[j] = kp_[j];
        cmd.kd[j] = kd_[j];
        cmd.tau_ff_nm[j] = ff[j];
        arm_tau_[j] = kp_[j] * (q_des_[j] - arm_fb_.q_rad[j]) +
                      kd_[j] * (v_des_[j] - arm_fb_.qd_rad_s[j]) + ff[j];
      }
    }
    if (!rig_.arm->write(cmd)) abort("arm did not accept a command");
  }
  rig_.tick();
  ++ticks_;
  const int64_t now = rig_.now_ns();
  last_step_ns_ = last_tick_ns_ < 0 ? 0 : now - last_tick_ns_;
  last_tick_ns_ = now;
  read_all();
  check();
}

void Session::run_for(double duration_s) {
  const auto n = static_cast<int64_t>(std::ceil(duration_s / rig_.period_s - 1e-9));
  for (int64_t i = 0; i < n; ++i) step();
}

void Session::read_all() {
  for (std::size_t k = 0; k < 2; ++k) {
    if (rig_.wrist[k] != nullptr) (void)rig_.wrist[k]->read(wrist_fb_[k]);
  }
  if (rig_.arm != nullptr) (void)rig_.arm->read(arm_fb_);
}

void Session::check() {
  for (std::size_t k = 0; k < 2; ++k) {
    if (rig_.wrist[k] == nullptr) continue;
    const auto& fb = wrist_fb_[k];
    if (fb.error_bits != 0)
      abort(fmt::format("wrist q{} reports error bits 0x{:02x}", k + 7, fb.error_bits));
    if (std::abs(fb.velocity_rad_s) > limits_.wrist_velocity_limit_rad_s) {
      abort(fmt::format("wrist q{} velocity {:.2f} rad/s above the limit {:.2f} rad/s", k + 7,
                        fb.velocity_rad_s, limits_.wrist_velocity_limit_rad_s));
    }
  }
  if (rig_.arm != nullptr) {
    for (std::size_t j = 0; j < 6; ++j) {
      if (std::abs(arm_fb_.qd_rad_s[j]) > limits_.arm_velocity_limit_rad_s) {
        abort(fmt::format("arm J{} velocity {:.2f} rad/s above the limit {:.2f} rad/s", j + 1,
                          arm_fb_.qd_rad_s[j], limits_.arm_velocity_limit_rad_s));
      }
    }
    if (arm_mode_ != ArmMode::kOff && model_) {
      for (int j = 0; j < 6; ++j) {
        const auto& jt = model_->chain().joint(j);
        const double q = arm_fb_.q_rad[static_cast<std::size_t>(j)];
        if (q < jt.lower || q > jt.upper) {
          abort(fmt::format("arm J{} at {:.3f} rad outside its limits [{:.3f}, {:.3f}]", j + 1, q,
                            jt.lower, jt.upper));
        }
      }
    }
  }
}

void Session::stop() noexcept {
  wrist_cmd_ = {0.0, 0.0};
  wrist_hold_ = false;
  arm_mode_ = ArmMode::kOff;
  for (auto* w : rig_.wrist) {
    if (w != nullptr) (void)w->write_current(0.0);
  }
  if (rig_.arm != nullptr) (void)rig_.arm->write(devices::MitCommand{});
}

void Session::abort(const std::string& why) {
  stop();
  throw Aborted("calibration aborted: " + why + " (zero current and zero torque commanded)");
}

void Session::ask(const Request& r) {
  // Never hold current while a person handles the console — except the wrist's hold (≤ 1 A)
  // while a person's hands are on the arm's links, away from the handle.
  if (!r.keep_wrist_hold) {
    wrist_cmd_ = {0.0, 0.0};
    wrist_hold_ = false;
  }
  if (rig_.op == nullptr) abort(fmt::format("step needs an operator for '{}'", r.text));
  progress(">> " + r.text);
  rig_.op->request(r);
  read_all();
}

void Session::progress(const std::string& line) const {
  if (rig_.progress) rig_.progress(line);
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw std::runtime_error(fmt::format("cannot create '{}': {}", tmp, std::strerror(errno)));
  }
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error(fmt::format("cannot write '{}': {}", tmp, std::strerror(e)));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot flush '{}'", tmp));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error(
        fmt::format("cannot rename '{}' to '{}': {}", tmp, path, std::strerror(e)));
  }
}

void write_leader_config(const std::string& path, const leader::LeaderConfig& config,
                         const std::string& trailer) {
  leader::validate(config, path);
  write_file_atomic(path, "# Written by `openmaster calibrate` (docs/calibration.md).\n" +
                              core::to_yaml(config) + trailer);
}

namespace {
std::atomic<bool> g_interrupt{false};
extern "C" void on_sigint(int /*sig*/) { g_interrupt.store(true); }
}  // namespace

const std::atomic<bool>& interrupt_flag() { return g_interrupt; }

void install_sigint_handler() {
  struct sigaction sa {};
  sa.sa_handler = on_sigint;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, nullptr);
}

}  // namespace openmaster::calibration
