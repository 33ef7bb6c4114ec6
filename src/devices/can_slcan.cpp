// SLCAN (Lawicel ASCII) CAN backend over a serial port.

#include "devices/can_slcan.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include "core/realtime.hpp"
#include "devices/serial_baud.hpp"

namespace openmaster::devices {

namespace {

int64_t monotonic_ns() noexcept {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

constexpr char kHex[] = "0123456789ABCDEF";

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

// `n` hex digits of `s` from `at` into `out`; false on a non-hex digit.
bool parse_hex(std::string_view s, std::size_t at, std::size_t n, uint32_t& out) noexcept {
  uint32_t v = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int d = hex_value(s[at + i]);
    if (d < 0) return false;
    v = (v << 4) | static_cast<uint32_t>(d);
  }
  out = v;
  return true;
}

}  // namespace

namespace slcan {

std::optional<int> bitrate_code(uint32_t bitrate) {
  constexpr uint32_t kRates[] = {10'000,  20'000,  50'000,  100'000,  125'000,
                                 250'000, 500'000, 800'000, 1'000'000};
  for (int i = 0; i < 9; ++i) {
    if (kRates[i] == bitrate) return i;
  }
  return std::nullopt;
}

std::size_t encode_frame(const CanFrame& f, std::span<char, kMaxLine> out) noexcept {
  if (f.error() || f.dlc > 8) return 0;
  const bool ext = f.extended();
  if (f.id > (ext ? kCanExtendedIdMask : kCanStandardIdMask)) return 0;
  std::size_t n = 0;
  out[n++] = f.rtr() ? (ext ? 'R' : 'r') : (ext ? 'T' : 't');
  const int digits = ext ? 8 : 3;
  for (int i = digits - 1; i >= 0; --i) out[n++] = kHex[(f.id >> (4 * i)) & 0xF];
  out[n++] = static_cast<char>('0' + f.dlc);
  if (!f.rtr()) {
    for (uint8_t i = 0; i < f.dlc; ++i) {
      out[n++] = kHex[f.data[i] >> 4];
      out[n++] = kHex[f.data[i] & 0xF];
    }
  }
  out[n++] = '\r';
  return n;
}

Line parse_line(std::string_view s) noexcept {
  Line l;
  if (s.empty()) {
    l.kind = LineKind::kOk;
    return l;
  }
  const char c = s[0];
  if ((c == 'z' || c == 'Z') && s.size() == 1) {
    l.kind = LineKind::kQueued;
    return l;
  }
  if (c == 'F') {
    uint32_t v = 0;
    if (s.size() != 3 || !parse_hex(s, 1, 2, v)) {
      l.error = "status reply is not F + 2 hex digits";
      return l;
    }
    l.kind = LineKind::kStatus;
    l.status = static_cast<uint8_t>(v);
    return l;
  }
  if (c == 'V' || c == 'v' || c == 'N') {
    l.kind = c == 'N' ? LineKind::kSerial : LineKind::kVersion;
    l.text = s.substr(1);
    return l;
  }
  if (c != 't' && c != 'T' && c != 'r' && c != 'R') {
    l.error = "unknown line (not a frame, status, version or acknowledgement)";
    return l;
  }
  const bool ext = c == 'T' || c == 'R';
  const bool rtr = c == 'r' || c == 'R';
  const std::size_t id_digits = ext ? 8 : 3;
  if (s.size() < 1 + id_digits + 1) {
    l.error = "frame line too short for its identifier and length";
    return l;
  }
  uint32_t id = 0;
  if (!parse_hex(s, 1, id_digits, id)) {
    l.error = "frame identifier is not hex";
    return l;
  }
  if (id > (ext ? kCanExtendedIdMask : kCanStandardIdMask)) {
    l.error = "frame identifier out of range";
    return l;
  }
  const char dlc_char = s[1 + id_digits];
  if (dlc_char < '0' || dlc_char > '8') {
    l.error = "frame length is not 0..8";
    return l;
  }
  const auto dlc = static_cast<uint8_t>(dlc_char - '0');
  const std::size_t data_chars = rtr ? 0 : 2U * dlc;
  const std::size_t body = 1 + id_digits + 1 + data_chars;
  // The adapter may append a 4-digit hex timestamp (ms); nothing else may follow.
  if (s.size() != body && s.size() != body + 4) {
    l.error = "frame line length does not match its DLC";
    return l;
  }
  CanFrame& f = l.frame;
  f.id = id;
  f.dlc = dlc;
  f.flags = static_cast<uint8_t>((ext ? can_flags::kExtended : 0) | (rtr ? can_flags::kRtr : 0));
  for (std::size_t i = 0; i < data_chars / 2; ++i) {
    uint32_t b = 0;
    if (!parse_hex(s, 2 + id_digits + 2 * i, 2, b)) {
      l.error = "frame data is not hex";
      return l;
    }
    f.data[i] = static_cast<uint8_t>(b);
  }
  if (s.size() == body + 4) {
    uint32_t ts = 0;
    if (!parse_hex(s, body, 4, ts)) {
      l.error = "frame timestamp is not hex";
      return l;
    }
  }
  l.kind = LineKind::kFrame;
  return l;
}

CanBusState state_from_status(uint8_t flags) noexcept {
  if ((flags & status::kErrorPassive) != 0) return CanBusState::kErrorPassive;
  if ((flags & status::kErrorWarning) != 0) return CanBusState::kErrorWarning;
  return CanBusState::kErrorActive;
}

LineSplitter::Event LineSplitter::feed(char c) noexcept {
  if (done_) {
    len_ = 0;
    done_ = false;
  }
  if (c == '\a') {
    len_ = 0;
    overlong_ = false;
    return Event::kBell;
  }
  if (c == '\n') return Event::kNone;
  if (c == '\r') {
    done_ = true;
    if (overlong_) {
      overlong_ = false;
      return Event::kOverlong;
    }
    return Event::kLine;
  }
  if (overlong_) return Event::kNone;
  if (len_ >= kMaxLine) {
    overlong_ = true;
    len_ = 0;
    return Event::kNone;
  }
  buf_[len_++] = c;
  return Event::kNone;
}

}  // namespace slcan

bool is_slcan_interface(std::string_view interface) { return interface.starts_with("slcan:"); }

SlcanConfig SlcanConfig::parse(std::string_view interface) {
  if (!is_slcan_interface(interface)) {
    throw std::invalid_argument("'" + std::string(interface) +
                                "' is not an SLCAN interface (slcan:PATH[@BITRATE])");
  }
  SlcanConfig c;
  std::string_view rest = interface.substr(6);
  const auto at = rest.rfind('@');
  if (at != std::string_view::npos) {
    const std::string_view rate = rest.substr(at + 1);
    uint32_t v = 0;
    const auto [p, ec] = std::from_chars(rate.data(), rate.data() + rate.size(), v);
    if (ec != std::errc() || p != rate.data() + rate.size() || !slcan::bitrate_code(v)) {
      throw std::invalid_argument("'" + std::string(interface) + "': bitrate '" +
                                  std::string(rate) +
                                  "' is not one of 10000 20000 50000 100000 125000 250000 500000 "
                                  "800000 1000000 bit/s");
    }
    c.bitrate = v;
    rest = rest.substr(0, at);
  }
  if (rest.empty()) {
    throw std::invalid_argument("'" + std::string(interface) + "': no serial device path");
  }
  c.path = std::string(rest);
  return c;
}

// ---- port -------------------------------------------------------------------------------------

SlcanPort::SlcanPort(SlcanConfig config) : config_(std::move(config)) {
  const auto code = slcan::bitrate_code(config_.bitrate);
  if (!code) {
    throw std::invalid_argument("SLCAN " + config_.path + ": no bitrate code for " +
                                std::to_string(config_.bitrate) + " bit/s");
  }
  fd_ = ::open(config_.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) {
    throw std::runtime_error("SLCAN " + config_.path + ": cannot open: " + std::strerror(errno));
  }
  termios tio{};
  if (::tcgetattr(fd_, &tio) != 0) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error("SLCAN " + config_.path +
                             ": not a serial device: " + std::strerror(err));
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB);
  if (config_.serial_baud != 0) {
    const std::optional<speed_t> b = termios_baud(config_.serial_baud);
    if (!b) {
      ::close(fd_);
      throw std::invalid_argument("SLCAN " + config_.path + ": unsupported serial baud " +
                                  std::to_string(config_.serial_baud));
    }
    ::cfsetispeed(&tio, *b);
    ::cfsetospeed(&tio, *b);
  }
  ::tcsetattr(fd_, TCSANOW, &tio);
  ::tcflush(fd_, TCIOFLUSH);
  if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) {
    ::close(fd_);
    throw std::runtime_error("SLCAN " + config_.path + ": pipe: " + std::strerror(errno));
  }
  state_.store(CanBusState::kErrorActive);
  thread_ = std::thread([this] { reader(); });
  try {
    // Clear a half-sent command from before, then close (refused when already closed), set the
    // bitrate and open the channel. Version and status are optional in the protocol's clones.
    command("", true);
    command("C", true);
    // Set-up takes each answer as the one to the command it last sent: an answer left over (to a
    // previous owner's last command, or its status poll) would put every later one off by one.
    await_quiet_line(20);
    command("S" + std::to_string(*code), false);
    command("O", false);
    version_ = command("V", true);
    // Status flags where the adapter has them (some clones answer BEL): then polled.
    status_supported_ = command("F", true) == "F";
    last_status_ns_.store(monotonic_ns());
    opened_.store(true);
  } catch (...) {
    stop_.store(true);
    (void)!::write(wake_[1], "x", 1);
    thread_.join();
    ::close(wake_[0]);
    ::close(wake_[1]);
    ::close(fd_);
    throw;
  }
}

SlcanPort::~SlcanPort() {
  // Close the channel and wait for the adapter's answer (bounded by reply_timeout_ms; at once
  // when the bus is down): a reply still on its way when the device is opened again would be
  // taken by the next SlcanPort as the answer to one of its own set-up commands, one off, and
  // its 'S' refused (the channel not yet closed when it came).
  try {
    (void)command("C", true);
  } catch (...) {
    // Not written (unplugged): nothing to wait for.
  }
  stop_.store(true);
  (void)!::write(wake_[1], "x", 1);
  if (thread_.joinable()) thread_.join();
  ::close(wake_[0]);
  ::close(wake_[1]);
  ::close(fd_);
}

std::string SlcanPort::command(std::string_view cmd, bool bell_ok) {
  {
    std::lock_guard lk(reply_mutex_);
    replies_.clear();
    awaiting_ = true;
  }
  struct Done {
    SlcanPort& p;
    ~Done() {
      std::lock_guard lk(p.reply_mutex_);
      p.awaiting_ = false;
    }
  } done{*this};
  std::array<char, 16> line{};
  const std::size_t n = std::min(cmd.size(), line.size() - 1);
  std::copy_n(cmd.begin(), n, line.begin());
  line[n] = '\r';
  if (!write_line(std::span<const char>(line.data(), n + 1))) {
    throw std::runtime_error("SLCAN " + config_.path + ": cannot write '" + std::string(cmd) + "'");
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.reply_timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    {
      std::lock_guard lk(reply_mutex_);
      if (!replies_.empty()) {
        const std::string r = replies_.front();
        if (r == "\a" && !bell_ok) {
          throw std::runtime_error("SLCAN " + config_.path + ": the adapter refused '" +
                                   std::string(cmd) + "' (BEL)");
        }
        return r == "\a" ? "" : r;
      }
    }
    if (state_.load() == CanBusState::kDown) break;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  if (bell_ok && cmd != "O" && !cmd.starts_with('S')) return "";
  throw std::runtime_error("SLCAN " + config_.path + ": no reply to '" + std::string(cmd) +
                           "' within " + std::to_string(config_.reply_timeout_ms) +
                           " ms (is it an SLCAN adapter?)");
}

void SlcanPort::await_quiet_line(int quiet_ms) {
  {
    std::lock_guard lk(reply_mutex_);
    replies_.clear();
    awaiting_ = true;
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.reply_timeout_ms);
  auto quiet_since = std::chrono::steady_clock::now();
  for (;;) {
    const auto now = std::chrono::steady_clock::now();
    {
      std::lock_guard lk(reply_mutex_);
      if (!replies_.empty()) {
        replies_.clear();
        quiet_since = now;
      }
    }
    if (now - quiet_since >= std::chrono::milliseconds(quiet_ms) || now >= deadline) break;
    if (state_.load() == CanBusState::kDown) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::lock_guard lk(reply_mutex_);
  replies_.clear();
  awaiting_ = false;
}

std::unique_ptr<SlcanEndpoint> SlcanPort::open_endpoint(std::string name) {
  std::unique_ptr<SlcanEndpoint> e(new SlcanEndpoint(*this, std::move(name)));
  std::lock_guard lk(endpoints_mutex_);
  endpoints_.push_back(e.get());
  return e;
}

void SlcanPort::detach(SlcanEndpoint* endpoint) {
  std::lock_guard lk(endpoints_mutex_);
  endpoints_.erase(std::remove(endpoints_.begin(), endpoints_.end(), endpoint), endpoints_.end());
}

std::string SlcanPort::version() const { return version_; }

SlcanPortStats SlcanPort::stats() const noexcept {
  SlcanPortStats s;
  s.lines = lines_.load();
  s.frames = frames_.load();
  s.malformed = malformed_.load();
  s.bells = bells_.load();
  s.queued_acks = queued_acks_.load();
  s.status_replies = status_replies_.load();
  s.tx_partial = tx_partial_.load();
  return s;
}

bool SlcanPort::write_line(std::span<const char> line) noexcept {
  while (tx_lock_.test_and_set(std::memory_order_acquire)) {
  }
  bool ok = true;
  std::size_t backlog = tx_backlog_len_.load(std::memory_order_relaxed);
  // What the line took only in part last time goes first; a new line waits behind it.
  if (backlog > 0) {
    const ssize_t w = ::write(fd_, tx_backlog_.data(), backlog);
    if (w > 0) {
      std::memmove(tx_backlog_.data(), tx_backlog_.data() + w,
                   backlog - static_cast<std::size_t>(w));
      backlog -= static_cast<std::size_t>(w);
    }
  }
  if (line.empty()) {
    // Only the backlog was to be flushed.
  } else if (backlog > 0) {
    ok = backlog + line.size() <= tx_backlog_.size();
    if (ok) {
      std::copy(line.begin(), line.end(),
                tx_backlog_.begin() + static_cast<std::ptrdiff_t>(backlog));
      backlog += line.size();
    }
  } else {
    const ssize_t w = ::write(fd_, line.data(), line.size());
    if (w > 0 && static_cast<std::size_t>(w) < line.size()) {
      // Never half a frame on the line: keep the rest and send it before anything else.
      std::copy(line.begin() + w, line.end(), tx_backlog_.begin());
      backlog = line.size() - static_cast<std::size_t>(w);
      tx_partial_.fetch_add(1, std::memory_order_relaxed);
    } else if (w <= 0) {
      ok = false;
      if (w < 0 && errno != EAGAIN && errno != EINTR) state_.store(CanBusState::kDown);
    }
  }
  tx_backlog_len_.store(backlog, std::memory_order_relaxed);
  tx_lock_.clear(std::memory_order_release);
  return ok;
}

void SlcanPort::handle(const slcan::Line& line, int64_t stamp_ns) noexcept {
  using slcan::LineKind;
  switch (line.kind) {
    case LineKind::kFrame: {
      frames_.fetch_add(1, std::memory_order_relaxed);
      CanFrame f = line.frame;
      f.stamp_ns = stamp_ns;
      std::lock_guard lk(endpoints_mutex_);
      for (SlcanEndpoint* e : endpoints_) e->deliver(f);
      return;
    }
    case LineKind::kQueued:
      queued_acks_.fetch_add(1, std::memory_order_relaxed);
      return;
    case LineKind::kStatus:
      status_replies_.fetch_add(1, std::memory_order_relaxed);
      last_status_ns_.store(stamp_ns);
      state_.store(slcan::state_from_status(line.status));
      post_reply("F");
      return;
    case LineKind::kMalformed:
      malformed_.fetch_add(1, std::memory_order_relaxed);
      return;
    case LineKind::kOk:
    case LineKind::kVersion:
    case LineKind::kSerial:
      break;
  }
  post_reply(line.text);
}

void SlcanPort::post_reply(std::string_view text) noexcept {
  // Only while a set-up command waits for it (reader thread; not a real-time path).
  std::lock_guard lk(reply_mutex_);
  if (!awaiting_ || replies_.size() >= 16) return;
  try {
    replies_.emplace_back(text);
  } catch (...) {
  }
}

void SlcanPort::reader() {
  (void)core::enter_device_io_priority();  // the loop's feedback: as prompt as the loop
  slcan::LineSplitter split;
  std::array<char, 512> buf{};
  int64_t next_status_ns = monotonic_ns() + int64_t{config_.status_period_ms} * 1'000'000;
  bool status_asked = false;
  while (!stop_.load()) {
    pollfd p[2] = {{fd_, POLLIN, 0}, {wake_[0], POLLIN, 0}};
    if (tx_backlog_len_.load(std::memory_order_relaxed) > 0) p[0].events |= POLLOUT;
    const int64_t now = monotonic_ns();
    const int timeout_ms =
        static_cast<int>(std::clamp<int64_t>((next_status_ns - now) / 1'000'000, 0, 1000));
    const int rc = ::poll(p, 2, timeout_ms);
    if (stop_.load()) break;
    if (rc < 0 && errno != EINTR) break;
    if ((p[0].revents & POLLOUT) != 0) (void)write_line({});
    if ((p[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      const ssize_t n = ::read(fd_, buf.data(), buf.size());
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        // The device went away (EOF, EIO: unplugged or the emulator died). Nothing more to read.
        state_.store(CanBusState::kDown);
        break;
      }
      const int64_t stamp = monotonic_ns();
      for (ssize_t i = 0; i < n; ++i) {
        const auto ev = split.feed(buf[static_cast<std::size_t>(i)]);
        if (ev == slcan::LineSplitter::Event::kNone) continue;
        lines_.fetch_add(1, std::memory_order_relaxed);
        if (ev == slcan::LineSplitter::Event::kBell) {
          // Counted once the channel is open: a set-up refusal (C on a closed channel) is the
          // command's answer, not a fault.
          if (opened_.load(std::memory_order_relaxed))
            bells_.fetch_add(1, std::memory_order_relaxed);
          post_reply("\a");
        } else if (ev == slcan::LineSplitter::Event::kOverlong) {
          malformed_.fetch_add(1, std::memory_order_relaxed);
        } else {
          handle(slcan::parse_line(split.line()), stamp);
        }
      }
    }
    // Status flags: asked every period once the channel is open; an adapter that answered once
    // and then stops answering for stale_status_ms is down (a hung or unplugged adapter whose
    // device node stays).
    const int64_t t = monotonic_ns();
    if (t >= next_status_ns && opened_.load() && status_supported_) {
      static constexpr char kStatus[] = {'F', '\r'};
      (void)write_line(kStatus);
      status_asked = true;
      next_status_ns = t + int64_t{config_.status_period_ms} * 1'000'000;
    }
    if (status_asked && status_replies_.load() > 0 &&
        t - last_status_ns_.load() > int64_t{config_.stale_status_ms} * 1'000'000) {
      state_.store(CanBusState::kDown);
    }
  }
}

// ---- endpoint ---------------------------------------------------------------------------------

SlcanEndpoint::SlcanEndpoint(SlcanPort& port, std::string name)
    : port_(port), name_(std::move(name)) {}

SlcanEndpoint::~SlcanEndpoint() { port_.detach(this); }

bool SlcanEndpoint::send(const CanFrame& frame) noexcept {
  std::array<char, slcan::kMaxLine> line{};
  const std::size_t n = slcan::encode_frame(frame, line);
  if (n == 0 || port_.state() == CanBusState::kDown ||
      !port_.write_line(std::span<const char>(line.data(), n))) {
    tx_dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  tx_frames_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool SlcanEndpoint::receive(CanFrame& out) noexcept {
  if (!queue_.try_pop(out)) return false;
  rx_frames_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool SlcanEndpoint::wait_receive(CanFrame& out, int64_t timeout_ns) {
  const int64_t deadline = monotonic_ns() + timeout_ns;
  while (true) {
    if (receive(out)) return true;
    if (monotonic_ns() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

void SlcanEndpoint::set_filters(std::span<const CanFilter> filters) {
  std::lock_guard lk(port_.endpoints_mutex_);
  filters_.assign(filters.begin(), filters.end());
}

void SlcanEndpoint::deliver(const CanFrame& frame) noexcept {
  if (!can_filter_match(filters_, frame)) return;
  (void)queue_.try_push(frame);  // a full queue counts the drop (rx_overruns)
}

CanBusStats SlcanEndpoint::stats() const noexcept {
  CanBusStats s;
  s.tx_frames = tx_frames_.load();
  s.tx_dropped = tx_dropped_.load();
  s.rx_frames = rx_frames_.load();
  s.rx_overruns = queue_.dropped();
  return s;
}

}  // namespace openmaster::devices
