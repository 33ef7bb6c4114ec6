// Simulated SLCAN adapter on a pseudo-terminal.

#include "devices/emulator_slcan.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace openmaster::devices {
namespace {

int64_t steady_ns() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

SlcanAdapterEmulator::SlcanAdapterEmulator(SlcanAdapterEmulatorConfig config, VirtualCanBus& bus)
    : config_(std::move(config)) {
  if (config_.link_path.empty()) throw std::invalid_argument("SLCAN emulator: link_path empty");
  const int m = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (m < 0 || ::grantpt(m) != 0 || ::unlockpt(m) != 0) {
    const int err = errno;
    if (m >= 0) ::close(m);
    throw std::runtime_error(std::string("SLCAN emulator: posix_openpt failed: ") +
                             std::strerror(err));
  }
  ::fcntl(m, F_SETFL, ::fcntl(m, F_GETFL) | O_NONBLOCK);
  char name[128];
  if (::ptsname_r(m, name, sizeof(name)) != 0) {
    ::close(m);
    throw std::runtime_error("SLCAN emulator: ptsname_r failed");
  }
  slave_ = name;
  slave_keep_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  termios tio{};
  if (slave_keep_ >= 0 && ::tcgetattr(slave_keep_, &tio) == 0) {
    ::cfmakeraw(&tio);  // raw from the start: no echo of the host's commands back to it
    ::tcsetattr(slave_keep_, TCSANOW, &tio);
  }
  ::unlink(config_.link_path.c_str());
  if (::symlink(slave_.c_str(), config_.link_path.c_str()) != 0) {
    const int err = errno;
    ::close(m);
    if (slave_keep_ >= 0) ::close(slave_keep_);
    throw std::runtime_error("SLCAN emulator: symlink " + config_.link_path + " → " + slave_ +
                             " failed: " + std::strerror(err));
  }
  master_ = m;
  endpoint_ = bus.open("slcan-adapter");
  endpoint_->set_listener(this);
}

SlcanAdapterEmulator::~SlcanAdapterEmulator() {
  stop();
  endpoint_->set_listener(nullptr);
  endpoint_.reset();
  hang_up();
  ::unlink(config_.link_path.c_str());
}

void SlcanAdapterEmulator::start() {
  if (thread_.joinable()) return;
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void SlcanAdapterEmulator::stop() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void SlcanAdapterEmulator::hang_up() {
  hung_up_.store(true);  // the command thread ends within one poll period
  if (thread_.joinable() && std::this_thread::get_id() != thread_.get_id()) thread_.join();
  std::lock_guard lk(write_mutex_);
  if (master_ < 0) return;
  open_.store(false);
  if (slave_keep_ >= 0) ::close(slave_keep_);
  slave_keep_ = -1;
  // Closing the master hangs the line up: the host's reads of the slave return EIO.
  ::close(master_);
  master_ = -1;
}

SlcanAdapterEmulatorStats SlcanAdapterEmulator::stats() const {
  SlcanAdapterEmulatorStats s;
  s.host_frames = host_frames_.load();
  s.bus_frames = bus_frames_.load();
  s.bus_dropped = bus_dropped_.load();
  s.commands = commands_.load();
  s.bells = bells_.load();
  s.opens = opens_.load();
  s.bitrate_code = bitrate_code_.load();
  s.open = open_.load();
  return s;
}

bool SlcanAdapterEmulator::write_all(const char* data, std::size_t n) noexcept {
  // With write_mutex_ held. Like an adapter's own FIFO towards USB: what the pty cannot take now
  // waits in order behind what came before (the command thread flushes it when the line is
  // writable); only a full FIFO drops the line, whole.
  if (master_ < 0) return false;
  flush_locked();
  if (out_len_ + n > out_.size()) return false;
  if (out_len_ == 0) {
    const ssize_t w = ::write(master_, data, n);
    if (w == static_cast<ssize_t>(n)) return true;
    const std::size_t done = w > 0 ? static_cast<std::size_t>(w) : 0;
    std::memcpy(out_.data(), data + done, n - done);
    out_len_ = n - done;
    return true;
  }
  std::memcpy(out_.data() + out_len_, data, n);
  out_len_ += n;
  return true;
}

void SlcanAdapterEmulator::flush_locked() noexcept {
  if (out_len_ == 0 || master_ < 0) return;
  const ssize_t w = ::write(master_, out_.data(), out_len_);
  if (w <= 0) return;
  const auto done = static_cast<std::size_t>(w);
  std::memmove(out_.data(), out_.data() + done, out_len_ - done);
  out_len_ -= done;
}

bool SlcanAdapterEmulator::write_raw(std::string_view bytes) {
  std::lock_guard lk(write_mutex_);
  return write_all(bytes.data(), bytes.size());
}

void SlcanAdapterEmulator::on_frame(const CanFrame& frame) noexcept {
  if (!open_.load() || unresponsive_.load()) {
    bus_dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  std::array<char, slcan::kMaxLine> line{};
  const std::size_t n = slcan::encode_frame(frame, line);
  std::lock_guard lk(write_mutex_);
  if (n > 0 && write_all(line.data(), n)) {
    bus_frames_.fetch_add(1, std::memory_order_relaxed);
  } else {
    bus_dropped_.fetch_add(1, std::memory_order_relaxed);
  }
}

void SlcanAdapterEmulator::reply(std::string_view text) noexcept {
  std::array<char, 40> b{};
  const std::size_t n = std::min(text.size(), b.size() - 1);
  std::copy_n(text.begin(), n, b.begin());
  b[n] = '\r';
  answer(b.data(), n + 1, true);
}

void SlcanAdapterEmulator::bell() noexcept {
  bells_.fetch_add(1, std::memory_order_relaxed);
  answer("\a", 1, false);
}

void SlcanAdapterEmulator::answer(const char* data, std::size_t n, bool repeatable) noexcept {
  const int delay_ms = answer_delay_ms_.load();
  const int repeat_ms = repeatable ? repeat_delay_ms_.exchange(-1) : -1;
  std::lock_guard lk(write_mutex_);
  const int64_t now = steady_ns();
  auto queue = [&](int64_t due_ns) {
    DueAnswer a;
    a.due_ns = due_ns;
    a.len = std::min(n, a.text.size());
    std::copy_n(data, a.len, a.text.begin());
    // Kept in due order (a repeat may be due after answers queued later).
    auto at = std::find_if(due_.begin(), due_.end(),
                           [&](const DueAnswer& d) { return d.due_ns > due_ns; });
    try {
      due_.insert(at, a);
    } catch (...) {
    }
  };
  if (delay_ms > 0 || !due_.empty()) {
    queue(now + int64_t{delay_ms} * 1'000'000);
  } else {
    (void)write_all(data, n);
  }
  if (repeat_ms >= 0) queue(now + int64_t{delay_ms + repeat_ms} * 1'000'000);
}

void SlcanAdapterEmulator::write_due_answers() noexcept {
  std::lock_guard lk(write_mutex_);
  const int64_t now = steady_ns();
  std::size_t k = 0;
  while (k < due_.size() && due_[k].due_ns <= now) {
    (void)write_all(due_[k].text.data(), due_[k].len);
    ++k;
  }
  due_.erase(due_.begin(), due_.begin() + static_cast<std::ptrdiff_t>(k));
}

void SlcanAdapterEmulator::command(std::string_view line) {
  if (unresponsive_.load()) return;
  if (line.empty()) {  // an empty command: the adapter answers CR
    reply("");
    return;
  }
  const char c = line[0];
  if (c == 't' || c == 'T' || c == 'r' || c == 'R') {
    const slcan::Line l = slcan::parse_line(line);
    if (l.kind != slcan::LineKind::kFrame || !open_.load()) {
      bell();
      return;
    }
    CanFrame f = l.frame;
    if (!endpoint_->send(f)) {
      bell();
      return;
    }
    host_frames_.fetch_add(1, std::memory_order_relaxed);
    if (config_.acknowledge_frames) {
      reply(c == 't' || c == 'r' ? "z" : "Z");
    } else {
      reply("");
    }
    return;
  }
  commands_.fetch_add(1, std::memory_order_relaxed);
  if (c == 'O' && line.size() == 1) {
    if (open_.load() || bitrate_code_.load() > 8) {
      bell();  // already open, or no bitrate set
      return;
    }
    open_.store(true);
    opens_.fetch_add(1, std::memory_order_relaxed);
    reply("");
  } else if (c == 'C' && line.size() == 1) {
    if (!open_.exchange(false)) {
      bell();
      return;
    }
    reply("");
  } else if (c == 'S' && line.size() == 2 && line[1] >= '0' && line[1] <= '8') {
    if (open_.load()) {
      bell();  // the bitrate is set with the channel closed
      return;
    }
    bitrate_code_.store(static_cast<uint32_t>(line[1] - '0'));
    reply("");
  } else if (c == 'F' && line.size() == 1) {
    char b[4];
    std::snprintf(b, sizeof(b), "F%02X", status_flags_.load());
    reply(b);
  } else if (c == 'V' && line.size() == 1) {
    reply("V" + config_.version);
  } else {
    bell();
  }
}

void SlcanAdapterEmulator::run() {
  slcan::LineSplitter split;
  std::array<char, 512> buf{};
  while (!stop_.load() && !hung_up_.load()) {
    short events = POLLIN;
    {
      std::lock_guard lk(write_mutex_);
      if (out_len_ > 0) events |= POLLOUT;
    }
    write_due_answers();
    bool answers_due = false;
    {
      std::lock_guard lk(write_mutex_);
      answers_due = !due_.empty();
    }
    pollfd p{master_, events, 0};
    const int rc = ::poll(&p, 1, out_len_pending() || answers_due ? 1 : 20);
    if ((p.revents & POLLOUT) != 0 || out_len_pending()) {
      std::lock_guard lk(write_mutex_);
      flush_locked();
    }
    if (rc <= 0 || (p.revents & POLLIN) == 0) continue;
    const ssize_t n = ::read(master_, buf.data(), buf.size());
    if (n <= 0) continue;
    for (ssize_t i = 0; i < n; ++i) {
      const auto ev = split.feed(buf[static_cast<std::size_t>(i)]);
      if (ev == slcan::LineSplitter::Event::kLine) {
        command(split.line());
      } else if (ev == slcan::LineSplitter::Event::kOverlong ||
                 ev == slcan::LineSplitter::Event::kBell) {
        bell();
      }
    }
  }
}

}  // namespace openmaster::devices
