#include "devices/emulator_grasp.hpp"

#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace openmaster::devices {

namespace {
int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

GraspEmulator::GraspEmulator(GraspEmulatorConfig config)
    : config_(std::move(config)), angle_deg_(config_.angle_deg) {
  if (config_.link_path.empty()) throw std::invalid_argument("grasp emulator: link_path is empty");
  std::lock_guard lock(mutex_);
  open_pty();
}

GraspEmulator::~GraspEmulator() {
  stop();
  std::lock_guard lock(mutex_);
  if (master_ >= 0) ::close(master_);
  ::unlink(config_.link_path.c_str());
}

void GraspEmulator::open_pty() {
  const int m = ::posix_openpt(O_RDWR | O_NOCTTY);
  if (m < 0 || ::grantpt(m) != 0 || ::unlockpt(m) != 0) {
    const int err = errno;
    if (m >= 0) ::close(m);
    throw std::runtime_error(std::string("grasp emulator: posix_openpt failed: ") +
                             std::strerror(err));
  }
  ::fcntl(m, F_SETFL, ::fcntl(m, F_GETFL) | O_NONBLOCK);
  ::fcntl(m, F_SETFD, FD_CLOEXEC);
  struct termios tio;
  if (::tcgetattr(m, &tio) == 0) {
    ::cfmakeraw(&tio);  // no echo / line discipline before the reader sets its own
    ::tcsetattr(m, TCSANOW, &tio);
  }
  char name[128];
  if (::ptsname_r(m, name, sizeof(name)) != 0) {
    ::close(m);
    throw std::runtime_error("grasp emulator: ptsname_r failed");
  }
  slave_ = name;
  ::unlink(config_.link_path.c_str());
  if (::symlink(slave_.c_str(), config_.link_path.c_str()) != 0) {
    const int err = errno;
    ::close(m);
    throw std::runtime_error("grasp emulator: symlink " + config_.link_path + " → " + slave_ +
                             " failed: " + std::strerror(err));
  }
  master_ = m;
  plugged_at_ns_ = steady_ns();
  header_due_ = config_.header;
}

void GraspEmulator::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void GraspEmulator::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void GraspEmulator::unplug() {
  std::lock_guard lock(mutex_);
  if (master_ < 0) return;
  ::unlink(config_.link_path.c_str());
  ::close(master_);
  master_ = -1;
}

void GraspEmulator::plug() {
  std::lock_guard lock(mutex_);
  if (master_ >= 0) return;
  open_pty();
}

bool GraspEmulator::plugged() const {
  std::lock_guard lock(mutex_);
  return master_ >= 0;
}

std::string GraspEmulator::slave_path() const {
  std::lock_guard lock(mutex_);
  return slave_;
}

bool GraspEmulator::write_raw(const std::string& bytes) {
  std::lock_guard lock(mutex_);
  if (master_ < 0) return false;
  return ::write(master_, bytes.data(), bytes.size()) == static_cast<ssize_t>(bytes.size());
}

bool GraspEmulator::write_sample(double angle_deg, long long t_ms) {
  std::lock_guard lock(mutex_);
  if (master_ < 0) return false;
  if (header_due_) {
    const char* h = "angle_deg,t_ms\r\n";
    if (::write(master_, h, std::strlen(h)) > 0) header_due_ = false;
  }
  char line[96];
  const int n = std::snprintf(line, sizeof(line), "%.2f,%lld\r\n", angle_deg, t_ms);
  if (n <= 0 || ::write(master_, line, static_cast<std::size_t>(n)) != n) return false;
  lines_.fetch_add(1);
  return true;
}

void GraspEmulator::run() {
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / config_.rate_hz));
  auto next = std::chrono::steady_clock::now();
  while (!stop_.load()) {
    next += period;
    std::this_thread::sleep_until(next);
    int64_t plugged_at = 0;
    {
      std::lock_guard lock(mutex_);
      plugged_at = plugged_at_ns_;
    }
    (void)write_sample(angle_deg_.load(), (steady_ns() - plugged_at) / 1'000'000);
  }
}

}  // namespace openmaster::devices
