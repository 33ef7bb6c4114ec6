#include "devices/emulator_pedal.hpp"

#include <fcntl.h>
#include <linux/input.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace openmaster::devices {

PedalEmulator::PedalEmulator(uint16_t key_code) : key_code_(key_code) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    throw std::runtime_error(std::string("pedal emulator: pipe2 failed: ") + std::strerror(errno));
  }
  read_fd_ = fds[0];
  write_fd_ = fds[1];
}

PedalEmulator::PedalEmulator(uint16_t key_code, std::string fifo_path)
    : key_code_(key_code), fifo_path_(std::move(fifo_path)) {
  ::unlink(fifo_path_.c_str());
  if (::mkfifo(fifo_path_.c_str(), 0600) != 0) {
    throw std::runtime_error("pedal emulator: mkfifo " + fifo_path_ + ": " + std::strerror(errno));
  }
  // O_RDWR: a FIFO opened for writing alone blocks until a reader comes (and fails non-blocking);
  // read-write keeps it open whatever the reader does. Writes never block: a full FIFO (a reader
  // that stopped reading) drops the event, as the kernel's evdev buffer does.
  write_fd_ = ::open(fifo_path_.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (write_fd_ < 0) {
    const int err = errno;
    ::unlink(fifo_path_.c_str());
    throw std::runtime_error("pedal emulator: open " + fifo_path_ + ": " + std::strerror(err));
  }
}

PedalEmulator::~PedalEmulator() {
  if (read_fd_ >= 0) ::close(read_fd_);
  if (write_fd_ >= 0) ::close(write_fd_);
  if (!fifo_path_.empty()) ::unlink(fifo_path_.c_str());
}

int PedalEmulator::take_read_fd() {
  const int fd = read_fd_;
  read_fd_ = -1;
  return fd;
}

void PedalEmulator::event(uint16_t type, uint16_t code, int32_t value) {
  struct input_event ev;
  std::memset(&ev, 0, sizeof(ev));
  struct timeval tv;
  ::gettimeofday(&tv, nullptr);
  ev.input_event_sec = tv.tv_sec;
  ev.input_event_usec = tv.tv_usec;
  ev.type = type;
  ev.code = code;
  ev.value = value;
  (void)write_raw(&ev, sizeof(ev));
}

void PedalEmulator::key(int value) {
  event(EV_MSC, MSC_SCAN, 0x70005);  // what USB keyboards send before the key
  event(EV_KEY, key_code_, value);
  event(EV_SYN, SYN_REPORT, 0);
}

void PedalEmulator::other_key(uint16_t code, int value) {
  event(EV_KEY, code, value);
  event(EV_SYN, SYN_REPORT, 0);
}

bool PedalEmulator::write_raw(const void* data, std::size_t n) {
  if (write_fd_ < 0) return false;
  return ::write(write_fd_, data, n) == static_cast<ssize_t>(n);
}

void PedalEmulator::unplug() {
  if (write_fd_ >= 0) ::close(write_fd_);
  write_fd_ = -1;
}

}  // namespace openmaster::devices
