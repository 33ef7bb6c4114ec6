#pragma once
// SLCAN backend: classic CAN over a serial port, in the Lawicel ASCII protocol that
// CANable/CANtact-class USB adapters (and the Lawicel CAN232/CANUSB) speak. It runs without
// kernel CAN support, so the same drivers reach the hardware through a USB serial adapter, and
// the tests reach a separate emulator process through a pty (SlcanAdapterEmulator).
//
//   SlcanPort port({.path = "/dev/ttyACM0", .bitrate = 1'000'000});   // opens the channel
//   std::unique_ptr<CanBus> arm = port.open_endpoint("arm");          // one per driver
//
// The protocol (one command or frame per line, each ended by CR):
//   host → adapter   C  close · Sn  bitrate (S0 10k … S8 1M) · O  open · F  status flags ·
//                    V  version · tIIILDD…  standard frame · TIIIIIIIILDD…  extended frame ·
//                    rIIIL / RIIIIIIIIL  remote frames
//   adapter → host   CR  OK · BEL (0x07)  error · z CR / Z CR  frame queued (t / T) ·
//                    Fhh CR  status · Vhhhh CR  version · frames as above, optionally followed
//                    by a 4-digit hex timestamp (ms) when the adapter's timestamps are on
//
// A port is one serial device: one reader thread reads and decodes it and hands each frame to
// the lock-free queue of every endpoint whose filters pass it (as two SocketCAN sockets on one
// interface each see every frame). send() encodes on the stack and writes without blocking; a
// frame the serial line cannot take now is dropped and counted, never half-written. The reader
// asks for the status flags every `status_period_ms` and maps them onto CanBusState; an adapter
// that stops answering or a device that disappears (EOF, EIO: unplugged) is kDown.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "core/spsc_ring.hpp"
#include "devices/can_bus.hpp"

namespace openmaster::devices {

namespace slcan {

// Longest line: "T" + 8 id + 1 dlc + 16 data + 4 timestamp + CR.
inline constexpr std::size_t kMaxLine = 31;

// "Sn" code of a bitrate (10k, 20k, 50k, 100k, 125k, 250k, 500k, 800k, 1M → 0…8); nullopt for
// any other bitrate.
std::optional<int> bitrate_code(uint32_t bitrate);

// The line for one frame, CR included ("t1238" + data + "\r"). Returns its length (≤ kMaxLine),
// 0 for a frame that cannot be sent (error flag, DLC > 8, an id wider than its kind).
std::size_t encode_frame(const CanFrame& frame, std::span<char, kMaxLine> out) noexcept;

// What one line from the adapter is (the CR not included).
enum class LineKind : uint8_t {
  kFrame,      // a received frame (frame filled in)
  kOk,         // empty line: the last command succeeded
  kQueued,     // "z" / "Z": a transmitted frame was queued
  kStatus,     // "Fhh": status flags (status filled in)
  kVersion,    // "Vhhhh" or "vhhhh" (text filled in)
  kSerial,     // "Nhhhh"
  kMalformed,  // anything else (error names why)
};
struct Line {
  LineKind kind = LineKind::kMalformed;
  CanFrame frame;
  uint8_t status = 0;
  std::string_view text;   // kVersion / kSerial: the digits
  const char* error = "";  // kMalformed: why (static text)
};
Line parse_line(std::string_view line) noexcept;

// Status flag bits of an "F" reply.
namespace status {
inline constexpr uint8_t kRxFifoFull = 1U << 0;
inline constexpr uint8_t kTxFifoFull = 1U << 1;
inline constexpr uint8_t kErrorWarning = 1U << 2;
inline constexpr uint8_t kDataOverrun = 1U << 3;
inline constexpr uint8_t kErrorPassive = 1U << 5;
inline constexpr uint8_t kArbitrationLost = 1U << 6;
inline constexpr uint8_t kBusError = 1U << 7;
}  // namespace status
CanBusState state_from_status(uint8_t flags) noexcept;

// Splits a byte stream into lines at CR (LF ignored); BEL is a line of its own. A line longer
// than kMaxLine is discarded to its CR and reported as malformed. Fixed buffer: no allocation.
class LineSplitter {
 public:
  enum class Event : uint8_t { kNone, kLine, kBell, kOverlong };
  // Feeds one byte; on kLine, line() is the line (valid until the next feed).
  Event feed(char c) noexcept;
  [[nodiscard]] std::string_view line() const noexcept { return {buf_.data(), len_}; }

 private:
  std::array<char, kMaxLine + 1> buf_{};
  std::size_t len_ = 0;
  bool overlong_ = false;
  bool done_ = false;
};

}  // namespace slcan

// "slcan:PATH[@BITRATE]" names an SLCAN port (bitrate in bit/s, default 1 Mbit/s); anything else
// is a SocketCAN interface name.
[[nodiscard]] bool is_slcan_interface(std::string_view interface);

struct SlcanConfig {
  std::string path;              // serial device (/dev/ttyACM0, /dev/serial/by-id/…, a pty)
  uint32_t bitrate = 1'000'000;  // CAN bitrate, bit/s (PiPER and MF4005: 1 Mbit/s)
  uint32_t serial_baud = 0;      // UART baud (0: leave as is; USB CDC adapters ignore it)
  int reply_timeout_ms = 500;    // set-up: how long to wait for each command's reply
  int status_period_ms = 100;    // how often the reader asks for the status flags
  int stale_status_ms = 1000;    // no reply to a status request for this long: kDown

  // Parses "slcan:PATH[@BITRATE]". Throws std::invalid_argument naming the text.
  static SlcanConfig parse(std::string_view interface);
};

struct SlcanPortStats {
  uint64_t lines = 0;        // lines read from the adapter
  uint64_t frames = 0;       // frames among them
  uint64_t malformed = 0;    // lines that are neither frames nor replies (counted, skipped)
  uint64_t bells = 0;        // BEL replies once open: a frame or command the adapter refused
  uint64_t queued_acks = 0;  // z / Z replies
  uint64_t status_replies = 0;
  uint64_t tx_partial = 0;  // frames the line took only in part (completed from the backlog)
};

class SlcanEndpoint;

class SlcanPort {
 public:
  // Opens the serial device raw (8N1, no flow control), closes any open channel, sets the
  // bitrate, opens the channel and starts the reader. Throws std::runtime_error naming the path
  // and the command when the device cannot be opened or does not answer like an SLCAN adapter,
  // std::invalid_argument for a bitrate the protocol has no code for.
  explicit SlcanPort(SlcanConfig config);
  ~SlcanPort();  // closes the channel ("C") and the device
  SlcanPort(const SlcanPort&) = delete;
  SlcanPort& operator=(const SlcanPort&) = delete;

  // Setup: a new endpoint (its own filters and receive queue). The port must outlive it.
  std::unique_ptr<SlcanEndpoint> open_endpoint(std::string name);

  [[nodiscard]] const SlcanConfig& config() const noexcept { return config_; }
  [[nodiscard]] std::string version() const;  // the adapter's "V" reply ("" when it gave none)
  [[nodiscard]] CanBusState state() const noexcept { return state_.load(); }
  [[nodiscard]] SlcanPortStats stats() const noexcept;

 private:
  friend class SlcanEndpoint;
  bool write_line(std::span<const char> line) noexcept;  // any thread; never blocks
  void detach(SlcanEndpoint* endpoint);
  void reader();
  void handle(const slcan::Line& line, int64_t stamp_ns) noexcept;
  void post_reply(std::string_view text) noexcept;
  std::string command(std::string_view cmd, bool bell_ok);  // set-up: send, wait for the reply
  void await_quiet_line(int quiet_ms);  // set-up: drop replies until none came for quiet_ms

  SlcanConfig config_;
  int fd_ = -1;
  int wake_[2] = {-1, -1};  // pipe: wakes the reader to stop
  std::string version_;

  std::mutex endpoints_mutex_;  // set-up only (open/close); the reader holds it while delivering
  std::vector<SlcanEndpoint*> endpoints_;

  std::atomic_flag tx_lock_ = ATOMIC_FLAG_INIT;  // one writer at a time (a few µs)
  std::array<char, 256> tx_backlog_{};           // the unwritten rest of a partly taken line
  std::atomic<std::size_t> tx_backlog_len_{0};   // written under tx_lock_

  std::atomic<CanBusState> state_{CanBusState::kDown};
  std::atomic<int64_t> last_status_ns_{0};
  std::atomic<uint64_t> lines_{0}, frames_{0}, malformed_{0}, bells_{0}, queued_acks_{0},
      status_replies_{0}, tx_partial_{0};

  // Set-up replies (command()): the reader posts each non-frame reply here while a command waits.
  std::mutex reply_mutex_;
  std::vector<std::string> replies_;
  bool awaiting_ = false;          // under reply_mutex_
  bool status_supported_ = false;  // set before opened_
  std::atomic<bool> opened_{false};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class SlcanEndpoint final : public CanBus {
 public:
  ~SlcanEndpoint() override;
  SlcanEndpoint(const SlcanEndpoint&) = delete;
  SlcanEndpoint& operator=(const SlcanEndpoint&) = delete;

  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }
  [[nodiscard]] bool send(const CanFrame& frame) noexcept override;
  [[nodiscard]] bool receive(CanFrame& out) noexcept override;
  [[nodiscard]] bool wait_receive(CanFrame& out, int64_t timeout_ns) override;
  void set_filters(std::span<const CanFilter> filters) override;
  [[nodiscard]] CanBusState bus_state() const noexcept override { return port_.state(); }
  [[nodiscard]] CanBusStats stats() const noexcept override;

 private:
  friend class SlcanPort;
  SlcanEndpoint(SlcanPort& port, std::string name);
  void deliver(const CanFrame& frame) noexcept;  // reader thread

  SlcanPort& port_;
  std::string name_;
  // Filters: replaced in set-up only, read by the reader under the port's endpoints mutex.
  std::vector<CanFilter> filters_;
  core::SpscRing<CanFrame, 4096> queue_;
  std::atomic<uint64_t> tx_frames_{0}, tx_dropped_{0}, rx_frames_{0};
};

}  // namespace openmaster::devices
