#include "devices/pedal_evdev.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace openmaster::devices {

namespace {
constexpr int64_t kNsPerMs = 1'000'000;
bool test_bit(const uint8_t* bits, int n) { return (bits[n / 8] >> (n % 8)) & 1U; }
}  // namespace

EvdevPedal::EvdevPedal(EvdevPedalConfig config, const core::Clock& clock)
    : config_(std::move(config)),
      clock_(clock),
      decoder_(static_cast<uint16_t>(config_.key_code)) {}

EvdevPedal::EvdevPedal(EvdevPedalConfig config, const core::Clock& clock, int fd)
    : config_(std::move(config)),
      clock_(clock),
      fd_(fd),
      fd_given_(true),
      decoder_(static_cast<uint16_t>(config_.key_code)) {
  if (fd_ >= 0) ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
}

EvdevPedal::~EvdevPedal() {
  if (fd_ >= 0) ::close(fd_);
}

bool EvdevPedal::open_path() {
  const int fd = ::open(config_.path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return false;
  fd_ = fd;
  int version = 0;
  is_evdev_ = ::ioctl(fd_, EVIOCGVERSION, &version) == 0;
  if (is_evdev_) {
    int clk = CLOCK_MONOTONIC;
    if (::ioctl(fd_, EVIOCSCLOCKID, &clk) != 0) is_evdev_ = false;
    if (config_.grab) ::ioctl(fd_, EVIOCGRAB, 1);
  }
  decoder_.reset();
  return true;
}

void EvdevPedal::configure() {
  const std::string at = "pedal '" + config_.name + "' (" +
                         (fd_given_ ? std::string("fd ") + std::to_string(fd_) : config_.path) +
                         ")";
  if (config_.key_code < 0 || config_.key_code > KEY_MAX) {
    throw std::invalid_argument(at + ": key_code must be 0…" + std::to_string(KEY_MAX) + ", got " +
                                std::to_string(config_.key_code));
  }
  if (config_.debounce_ms < 0 || config_.debounce_ms > 1000) {
    throw std::invalid_argument(at + ": debounce_ms must be 0…1000, got " +
                                std::to_string(config_.debounce_ms));
  }
  if (fd_given_) {
    if (fd_ < 0) throw std::invalid_argument(at + ": invalid file descriptor");
  } else if (fd_ < 0 && !open_path()) {
    const int err = errno;
    throw std::runtime_error(at + ": cannot open: " + std::strerror(err) +
                             " (plugged in? user in group input? path from /dev/input/by-id)");
  }
  if (is_evdev_) {
    uint8_t bits[KEY_MAX / 8 + 1];
    std::memset(bits, 0, sizeof(bits));
    if (::ioctl(fd_, EVIOCGBIT(EV_KEY, sizeof(bits)), bits) >= 0 &&
        !test_bit(bits, config_.key_code)) {
      throw std::runtime_error(at + ": device cannot send key code " +
                               std::to_string(config_.key_code) + " (check with evtest)");
    }
    resync();
  }
  state_ = DeviceState::kInactive;
  fault_ = {};
}

void EvdevPedal::activate() {
  if (state_ != DeviceState::kInactive) {
    throw std::logic_error("pedal '" + config_.name +
                           "': activate() needs state inactive, state is " +
                           device_state_name(state_));
  }
  state_ = DeviceState::kActive;
}

void EvdevPedal::deactivate() noexcept {
  if (state_ == DeviceState::kActive) state_ = DeviceState::kInactive;
}

void EvdevPedal::push(bool pressed, int64_t stamp_ns) noexcept {
  if (q_size_ == queue_.size()) {
    // drop the oldest: the newest level is what matters
    q_head_ = (q_head_ + 1) % queue_.size();
    --q_size_;
    ++queue_overflows_;
  }
  queue_[(q_head_ + q_size_) % queue_.size()] = PedalEvent{stamp_ns, pressed};
  ++q_size_;
}

void EvdevPedal::raw_level(bool pressed, int64_t stamp_ns) noexcept {
  raw_ = pressed;
  if (config_.debounce_ms == 0) {
    if (pressed != reported_) {
      reported_ = pressed;
      push(pressed, stamp_ns);
    }
    return;
  }
  if (pressed != reported_) {
    pending_ = true;
    pending_since_ns_ = stamp_ns;
  } else {
    pending_ = false;  // bounced back before the debounce time: no edge
  }
}

void EvdevPedal::resync() noexcept {
  uint8_t keys[KEY_MAX / 8 + 1];
  std::memset(keys, 0, sizeof(keys));
  if (fd_ >= 0 && ::ioctl(fd_, EVIOCGKEY(sizeof(keys)), keys) >= 0) {
    raw_level(test_bit(keys, config_.key_code), clock_.now_ns());
  }
}

void EvdevPedal::lose() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (reported_) push(false, clock_.now_ns());
  raw_ = reported_ = pending_ = false;
  state_ = DeviceState::kFault;
  fault_ = Fault{pedal_fault::kLost, "pedal device lost (reads as released)"};
}

void EvdevPedal::pump() noexcept {
  if (fd_ < 0) return;
  uint8_t buf[EvdevDecoder::kRecordSize * 32];
  for (int i = 0; i < 8; ++i) {
    const ssize_t n = ::read(fd_, buf, sizeof(buf));
    if (n > 0) {
      const int64_t host_now = clock_.now_ns();
      decoder_.feed(
          buf, static_cast<std::size_t>(n),
          [&](const EvdevKeyEvent& k) {
            raw_level(k.pressed, is_evdev_ ? k.event_time_ns : host_now);
          },
          [&] { resync(); });
      if (static_cast<std::size_t>(n) < sizeof(buf)) break;
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) break;
    lose();  // EOF (writer gone) or ENODEV/EIO (unplugged)
    break;
  }
}

bool EvdevPedal::poll(PedalEvent& out) noexcept {
  if (state_ == DeviceState::kUnconfigured) return false;
  if (q_size_ == 0) {
    pump();
    if (pending_ && clock_.now_ns() - pending_since_ns_ >= config_.debounce_ms * kNsPerMs) {
      pending_ = false;
      reported_ = raw_;
      push(raw_, pending_since_ns_);
    }
  }
  if (q_size_ == 0) return false;
  out = queue_[q_head_];
  q_head_ = (q_head_ + 1) % queue_.size();
  --q_size_;
  return true;
}

bool EvdevPedal::clear_fault() noexcept {
  if (state_ != DeviceState::kFault) return state_ == DeviceState::kInactive;
  if (fd_given_ || !open_path()) return false;
  if (is_evdev_) resync();
  state_ = DeviceState::kInactive;
  fault_ = {};
  return true;
}

}  // namespace openmaster::devices
