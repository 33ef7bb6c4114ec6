#include "devices/can_socket.hpp"

#include <fcntl.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <stdexcept>

namespace openmaster::devices {

namespace socketcan {

CanFrame from_kernel(const struct can_frame& k, int64_t stamp_ns) {
  CanFrame f;
  f.flags = 0;
  if ((k.can_id & CAN_ERR_FLAG) != 0U) {
    f.flags |= can_flags::kError;
    f.id = k.can_id & CAN_ERR_MASK;
  } else if ((k.can_id & CAN_EFF_FLAG) != 0U) {
    f.flags |= can_flags::kExtended;
    f.id = k.can_id & CAN_EFF_MASK;
  } else {
    f.id = k.can_id & CAN_SFF_MASK;
  }
  if ((k.can_id & CAN_RTR_FLAG) != 0U) f.flags |= can_flags::kRtr;
  f.dlc = k.can_dlc > 8 ? 8 : k.can_dlc;
  for (int i = 0; i < 8; ++i) f.data[i] = i < f.dlc ? k.data[i] : 0;
  f.stamp_ns = stamp_ns;
  return f;
}

struct can_frame to_kernel(const CanFrame& f) {
  struct can_frame k;
  std::memset(&k, 0, sizeof(k));
  if (f.extended()) {
    k.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
  } else {
    k.can_id = f.id & CAN_SFF_MASK;
  }
  if (f.rtr()) k.can_id |= CAN_RTR_FLAG;
  k.can_dlc = f.dlc > 8 ? 8 : f.dlc;
  for (int i = 0; i < k.can_dlc; ++i) k.data[i] = f.data[i];
  return k;
}

ErrorInfo decode_error_frame(const CanFrame& f) {
  ErrorInfo e;
  if (!f.error()) return e;
  const uint32_t cls = f.id;
  e.tx_timeout = (cls & CAN_ERR_TX_TIMEOUT) != 0U;
  e.lost_arbitration = (cls & CAN_ERR_LOSTARB) != 0U;
  e.controller_problem = (cls & CAN_ERR_CRTL) != 0U;
  e.protocol_violation = (cls & CAN_ERR_PROT) != 0U;
  e.transceiver_problem = (cls & CAN_ERR_TRX) != 0U;
  e.no_ack = (cls & CAN_ERR_ACK) != 0U;
  e.bus_off = (cls & CAN_ERR_BUSOFF) != 0U;
  e.bus_error = (cls & CAN_ERR_BUSERROR) != 0U;
  e.restarted = (cls & CAN_ERR_RESTARTED) != 0U;
  if (e.controller_problem && f.dlc >= 2) {
    const uint8_t c = f.data[1];
    e.rx_overflow = (c & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) != 0;
    e.warning = (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0;
    e.passive = (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    e.back_to_active = (c & CAN_ERR_CRTL_ACTIVE) != 0;
  }
  if (f.dlc >= 8) {
    e.tx_error_counter = f.data[6];
    e.rx_error_counter = f.data[7];
  }
  return e;
}

CanBusState next_state(CanBusState current, const ErrorInfo& e) {
  if (e.bus_off) return CanBusState::kBusOff;
  if (e.restarted || e.back_to_active) return CanBusState::kErrorActive;
  if (current == CanBusState::kBusOff || current == CanBusState::kDown) return current;
  if (e.passive) return CanBusState::kErrorPassive;
  if (e.warning) return CanBusState::kErrorWarning;
  return current;
}

int64_t realtime_stamp_from_cmsg(const struct msghdr& msg) {
  for (struct cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr;
       c = CMSG_NXTHDR(const_cast<struct msghdr*>(&msg), c)) {
    if (c->cmsg_level != SOL_SOCKET) continue;
    if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(struct timespec))) {
      struct timespec ts;
      std::memcpy(&ts, CMSG_DATA(c), sizeof(ts));
      return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    }
    if (c->cmsg_type == SCM_TIMESTAMP && c->cmsg_len >= CMSG_LEN(sizeof(struct timeval))) {
      struct timeval tv;
      std::memcpy(&tv, CMSG_DATA(c), sizeof(tv));
      return static_cast<int64_t>(tv.tv_sec) * 1'000'000'000 + tv.tv_usec * 1000;
    }
  }
  return -1;
}

}  // namespace socketcan

namespace {
int64_t clock_ns(clockid_t id) {
  struct timespec ts;
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
std::string errno_text(int err) { return std::string(std::strerror(err)); }
}  // namespace

SocketCanBus::SocketCanBus(SocketCanConfig config) : config_(std::move(config)) {
  filters_.reserve(16);
  open_socket();
}

SocketCanBus::~SocketCanBus() {
  if (fd_ >= 0) ::close(fd_);
}

void SocketCanBus::open_socket() {
  const std::string where = "SocketCAN interface '" + config_.interface + "'";
  if (config_.interface.empty() || config_.interface.size() >= IFNAMSIZ) {
    throw std::runtime_error(where + ": interface name must have 1…" +
                             std::to_string(IFNAMSIZ - 1) + " characters");
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int err = errno;
    throw std::runtime_error(
        where + ": socket(PF_CAN) failed: " + errno_text(err) +
        (err == EAFNOSUPPORT ? " (kernel without CAN support; modprobe can_raw)" : ""));
  }
  struct ifreq ifr;
  std::memset(&ifr, 0, sizeof(ifr));
  std::strncpy(ifr.ifr_name, config_.interface.c_str(), IFNAMSIZ - 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    const int err = errno;
    ::close(fd);
    throw std::runtime_error(where + ": no such interface (" + errno_text(err) +
                             "); bring it up with `ip link set " + config_.interface +
                             " type can bitrate 1000000 restart-ms 100 && ip link set " +
                             config_.interface + " up`");
  }
  if (config_.receive_error_frames) {
    const can_err_mask_t mask = CAN_ERR_MASK;
    ::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof(mask));
  }
  if (config_.kernel_timestamps) {
    const int on = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on));
  }
  {
    const int on = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on));
  }
  if (config_.receive_buffer_bytes > 0) {
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &config_.receive_buffer_bytes,
                 sizeof(config_.receive_buffer_bytes));
  }
  struct sockaddr_can addr;
  std::memset(&addr, 0, sizeof(addr));
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<struct sockaddr*>(&addr), sizeof(addr)) < 0) {
    const int err = errno;
    ::close(fd);
    throw std::runtime_error(where + ": bind failed: " + errno_text(err));
  }
  fd_ = fd;
  state_.store(CanBusState::kErrorActive);
  apply_filters();
}

void SocketCanBus::reopen() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  state_.store(CanBusState::kDown);
  open_socket();
  restarts_.fetch_add(1);
}

void SocketCanBus::apply_filters() {
  if (fd_ < 0) return;
  std::vector<struct can_filter> k;
  k.reserve(filters_.size());
  for (const CanFilter& f : filters_) {
    struct can_filter kf;
    kf.can_id = f.extended ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f.id & CAN_SFF_MASK);
    kf.can_mask = (f.extended ? (f.mask & CAN_EFF_MASK) : (f.mask & CAN_SFF_MASK)) | CAN_EFF_FLAG |
                  CAN_RTR_FLAG;
    k.push_back(kf);
  }
  if (k.empty()) {
    struct can_filter all;
    all.can_id = 0;
    all.can_mask = 0;
    k.push_back(all);
  }
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, k.data(),
                   static_cast<socklen_t>(k.size() * sizeof(struct can_filter))) < 0) {
    throw std::runtime_error("SocketCAN interface '" + config_.interface +
                             "': CAN_RAW_FILTER failed: " + errno_text(errno));
  }
}

void SocketCanBus::set_filters(std::span<const CanFilter> filters) {
  filters_.assign(filters.begin(), filters.end());
  apply_filters();
}

bool SocketCanBus::send(const CanFrame& frame) noexcept {
  if (fd_ < 0 || frame.dlc > 8 || state_.load() == CanBusState::kBusOff) {
    tx_dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  const struct can_frame k = socketcan::to_kernel(frame);
  const ssize_t n = ::write(fd_, &k, sizeof(k));
  if (n == static_cast<ssize_t>(sizeof(k))) {
    tx_frames_.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  tx_dropped_.fetch_add(1, std::memory_order_relaxed);
  if (n < 0 && (errno == ENETDOWN || errno == ENODEV || errno == ENXIO)) {
    state_.store(CanBusState::kDown);
  }
  return false;  // EAGAIN/ENOBUFS: TX queue full; the next cycle sends fresh values
}

bool SocketCanBus::read_one(CanFrame& out) noexcept {
  struct can_frame k;
  alignas(struct cmsghdr) char
      control[CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t)) + 64];
  struct iovec iov;
  iov.iov_base = &k;
  iov.iov_len = sizeof(k);
  struct msghdr msg;
  std::memset(&msg, 0, sizeof(msg));
  msg.msg_iov = &iov;
  msg.msg_iovlen = 1;
  msg.msg_control = control;
  msg.msg_controllen = sizeof(control);
  const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
  if (n < 0) {
    if (errno == ENETDOWN || errno == ENODEV) state_.store(CanBusState::kDown);
    return false;
  }
  if (n != static_cast<ssize_t>(sizeof(k))) return false;
  const int64_t mono_now = clock_ns(CLOCK_MONOTONIC);
  int64_t stamp = mono_now;
  const int64_t rt = socketcan::realtime_stamp_from_cmsg(msg);
  if (rt >= 0) {
    const int64_t offset = clock_ns(CLOCK_REALTIME) - mono_now;
    const int64_t s = rt - offset;
    if (s <= mono_now && mono_now - s < 1'000'000'000) stamp = s;  // ignore clock steps
  }
  for (struct cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
      uint32_t drops = 0;
      std::memcpy(&drops, CMSG_DATA(c), sizeof(drops));
      if (drops != last_drop_count_) {
        rx_overruns_.fetch_add(drops - last_drop_count_, std::memory_order_relaxed);
        last_drop_count_ = drops;
      }
    }
  }
  out = socketcan::from_kernel(k, stamp);
  if (out.error()) {
    error_frames_.fetch_add(1, std::memory_order_relaxed);
    const socketcan::ErrorInfo e = socketcan::decode_error_frame(out);
    const CanBusState before = state_.load();
    const CanBusState after = socketcan::next_state(before, e);
    if (after == CanBusState::kBusOff && before != CanBusState::kBusOff) {
      bus_off_count_.fetch_add(1, std::memory_order_relaxed);
    }
    if (before == CanBusState::kBusOff && after == CanBusState::kErrorActive) {
      restarts_.fetch_add(1, std::memory_order_relaxed);
    }
    state_.store(after);
  } else if (state_.load() == CanBusState::kBusOff) {
    // A data frame arrived: the controller is back on the bus.
    state_.store(CanBusState::kErrorActive);
    restarts_.fetch_add(1, std::memory_order_relaxed);
  }
  rx_frames_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool SocketCanBus::receive(CanFrame& out) noexcept {
  if (fd_ < 0) return false;
  return read_one(out);
}

bool SocketCanBus::wait_receive(CanFrame& out, int64_t timeout_ns) {
  if (fd_ < 0) return false;
  const int64_t deadline = clock_ns(CLOCK_MONOTONIC) + timeout_ns;
  for (;;) {
    if (read_one(out)) return true;
    const int64_t left = deadline - clock_ns(CLOCK_MONOTONIC);
    if (left <= 0) return false;
    struct pollfd p {
      fd_, POLLIN, 0
    };
    ::poll(&p, 1, static_cast<int>((left + 999'999) / 1'000'000));
  }
}

CanBusStats SocketCanBus::stats() const noexcept {
  CanBusStats s;
  s.tx_frames = tx_frames_.load();
  s.tx_dropped = tx_dropped_.load();
  s.rx_frames = rx_frames_.load();
  s.rx_overruns = rx_overruns_.load();
  s.error_frames = error_frames_.load();
  s.bus_off_count = bus_off_count_.load();
  s.restarts = restarts_.load();
  return s;
}

}  // namespace openmaster::devices
