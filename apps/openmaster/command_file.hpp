#pragma once
// --commands FILE: page commands as JSON lines ({"cmd":"estop","side":"both"}), read on a thread
// of its own as the file grows (a regular file or a FIFO), parsed with the page's own parser and
// queued for the control loop, which takes them with poll() (never blocks, never allocates).
// Each line is acknowledged on stdout ("<who>: command '…' queued") or refused on stderr.

#include <fcntl.h>
#include <fmt/core.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>

#include "core/spsc_ring.hpp"
#include "live/live_commands.hpp"

namespace openmaster::app {

class CommandFile {
 public:
  CommandFile(const std::string& path, std::string who) : who_(std::move(who)) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) throw std::runtime_error("--commands " + path + ": " + std::strerror(errno));
    thread_ = std::thread([this] { read_loop(); });
  }
  ~CommandFile() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
    ::close(fd_);
  }
  CommandFile(const CommandFile&) = delete;
  CommandFile& operator=(const CommandFile&) = delete;
  bool poll(live::LiveCommand& cmd) noexcept { return ring_.try_pop(cmd); }

 private:
  void read_loop() {
    std::string pending;
    std::array<char, 512> buf{};
    while (!stop_.load()) {
      const ssize_t n = ::read(fd_, buf.data(), buf.size());
      if (n <= 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        continue;
      }
      pending.append(buf.data(), static_cast<std::size_t>(n));
      std::size_t nl = 0;
      while ((nl = pending.find('\n')) != std::string::npos) {
        const std::string line = pending.substr(0, nl);
        pending.erase(0, nl + 1);
        if (!line.empty()) take(line);
      }
    }
  }
  void take(const std::string& line) {
    const auto bytes =
        std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(line.data()), line.size());
    const live::LiveCommandResult r = live::parse_live_command(live::kLiveControlTopic, bytes);
    if (!r.ok) {
      fmt::print(stderr, "{}: command '{}' refused: {}\n", who_, line, r.error);
    } else if (!ring_.try_push(r.command)) {
      fmt::print(stderr, "{}: command '{}' dropped (queue full)\n", who_, line);
    } else {
      fmt::print("{}: command '{}' queued\n", who_, line);
    }
    std::fflush(stdout);
  }

  std::string who_;
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  core::SpscRing<live::LiveCommand, 64> ring_;
  std::thread thread_;
};

}  // namespace openmaster::app
