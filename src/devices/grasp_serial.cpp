#include "devices/grasp_serial.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "core/realtime.hpp"
#include "devices/serial_baud.hpp"

namespace openmaster::devices {

namespace {
constexpr int64_t kNsPerMs = 1'000'000;
}  // namespace

GraspSerial::GraspSerial(GraspSerialConfig config, const core::Clock& clock)
    : config_(std::move(config)), clock_(clock) {}

GraspSerial::~GraspSerial() { deactivate(); }

int GraspSerial::open_port() const {
  const int fd = ::open(config_.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return -1;
  struct termios tio;
  if (::tcgetattr(fd, &tio) == 0) {
    ::cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    const speed_t b = termios_baud(config_.baud).value_or(B115200);
    ::cfsetispeed(&tio, b);
    ::cfsetospeed(&tio, b);
    ::tcsetattr(fd, TCSANOW, &tio);
    ::tcflush(fd, TCIFLUSH);
  }  // not a tty (FIFO, test file): read as is
  return fd;
}

void GraspSerial::configure() {
  const std::string at = "grasp sensor '" + config_.name + "' (" + config_.path + ")";
  if (config_.stale_after_ms <= 0 || config_.reconnect_period_ms <= 0) {
    throw std::invalid_argument(at + ": stale_after_ms and reconnect_period_ms must be > 0");
  }
  try {
    GraspLineParser probe(config_.format);
    (void)probe;
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(at + ": " + e.what());
  }
  const int fd = open_port();
  if (fd < 0) {
    const int err = errno;
    throw std::runtime_error(at + ": cannot open: " + std::strerror(err) +
                             " (plugged in? udev by-id path? user in group dialout?)");
  }
  ::close(fd);
  configured_ = true;
}

void GraspSerial::activate() {
  if (!configured_) {
    throw std::logic_error("grasp sensor '" + config_.name + "': activate() before configure()");
  }
  if (active_.load()) return;
  count_.store(0);
  stamp_ns_.store(-1);
  stop_.store(false);
  active_.store(true);
  thread_ = std::thread([this] { run(); });
}

void GraspSerial::deactivate() noexcept {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  active_.store(false);
  connected_.store(false);
}

void GraspSerial::publish(int64_t stamp_ns, double angle_deg) {
  const uint32_t s = seq_.load(std::memory_order_relaxed);
  seq_.store(s + 1, std::memory_order_relaxed);
  std::atomic_thread_fence(std::memory_order_release);
  stamp_ns_.store(stamp_ns, std::memory_order_relaxed);
  angle_deg_.store(angle_deg, std::memory_order_relaxed);
  count_.store(count_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  seq_.store(s + 2, std::memory_order_release);
}

bool GraspSerial::latest(GraspSample& out) const noexcept {
  for (int tries = 0; tries < 8; ++tries) {
    const uint32_t s1 = seq_.load(std::memory_order_acquire);
    if ((s1 & 1U) != 0) continue;
    GraspSample tmp;
    tmp.stamp_ns = stamp_ns_.load(std::memory_order_relaxed);
    tmp.angle_deg = angle_deg_.load(std::memory_order_relaxed);
    tmp.count = count_.load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (seq_.load(std::memory_order_relaxed) == s1) {
      out = tmp;
      return true;
    }
  }
  return false;  // writer kept the lock for 8 tries: report "no new sample" this cycle
}

bool GraspSerial::read(GraspSample& out) noexcept {
  if (!active_.load(std::memory_order_relaxed)) return false;
  GraspSample s;
  if (!latest(s) || s.count == 0) return false;
  if (clock_.now_ns() - s.stamp_ns > config_.stale_after_ms * kNsPerMs) return false;
  out = s;
  return true;
}

DeviceState GraspSerial::state() const noexcept {
  if (!configured_) return DeviceState::kUnconfigured;
  if (!active_.load()) return DeviceState::kInactive;
  return fault().any() ? DeviceState::kFault : DeviceState::kActive;
}

Fault GraspSerial::fault() const noexcept {
  if (!active_.load()) return {};
  if (!connected_.load()) return Fault{grasp_fault::kDisconnected, "grasp sensor disconnected"};
  const int64_t stamp = stamp_ns_.load(std::memory_order_relaxed);
  if (stamp < 0 || clock_.now_ns() - stamp > config_.stale_after_ms * kNsPerMs) {
    // freshly (re)connected and no line yet also counts as stale
    return Fault{grasp_fault::kStale, "grasp sensor samples stale"};
  }
  return {};
}

GraspSerialStats GraspSerial::stats() const {
  GraspSerialStats s;
  s.parser.samples = samples_.load();
  s.parser.headers = headers_.load();
  s.parser.garbage = garbage_.load();
  s.parser.too_long = too_long_.load();
  s.parser.bytes = bytes_.load();
  s.connects = connects_.load();
  s.disconnects = disconnects_.load();
  s.connected = connected_.load();
  s.rate_hz = rate_hz_.load();
  return s;
}

void GraspSerial::run() {
  (void)core::enter_device_io_priority();  // the loop's feedback: as prompt as the loop
  GraspLineParser parser(config_.format);
  int fd = -1;
  char buf[512];
  int64_t window_start_ns = clock_.now_ns();
  uint64_t window_start_count = 0;
  auto sync_stats = [&] {
    const GraspParserCounters& c = parser.counters();
    samples_.store(c.samples);
    headers_.store(c.headers);
    garbage_.store(c.garbage);
    too_long_.store(c.too_long);
    bytes_.store(c.bytes);
  };
  auto lose = [&] {
    if (fd >= 0) ::close(fd);
    fd = -1;
    connected_.store(false);
    disconnects_.fetch_add(1);
    parser.reset_line();
  };
  while (!stop_.load()) {
    if (fd < 0) {
      fd = open_port();
      if (fd < 0) {
        const auto until = std::chrono::steady_clock::now() +
                           std::chrono::milliseconds(config_.reconnect_period_ms);
        while (!stop_.load() && std::chrono::steady_clock::now() < until) {
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        continue;
      }
      parser.reset_line();
      connects_.fetch_add(1);
      connected_.store(true);
    }
    struct pollfd p {
      fd, POLLIN, 0
    };
    const int pr = ::poll(&p, 1, 20);
    if (pr < 0) {
      if (errno == EINTR) continue;
      lose();
      continue;
    }
    if (pr == 0) continue;
    if ((p.revents & POLLIN) == 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
      lose();
      continue;
    }
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n > 0) {
      const int64_t now = clock_.now_ns();
      parser.feed(buf, static_cast<std::size_t>(n), [&](double angle_deg) {
        double a = std::fmod(angle_deg, 360.0);
        if (a < 0.0) a += 360.0;
        publish(now, a);
      });
      sync_stats();
      const uint64_t count = count_.load();
      if (now - window_start_ns >= 500 * kNsPerMs) {
        rate_hz_.store(static_cast<double>(count - window_start_count) * 1e9 /
                       static_cast<double>(now - window_start_ns));
        window_start_ns = now;
        window_start_count = count;
      }
    } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
      lose();  // EOF (FIFO writer gone) or EIO (pty master closed / USB unplugged)
    }
  }
  if (fd >= 0) ::close(fd);
  connected_.store(false);
}

}  // namespace openmaster::devices
