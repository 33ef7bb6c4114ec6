#pragma once
// CAN layer: one classic CAN 2.0 frame type and one bus interface with two backends —
// SocketCanBus (Linux raw sockets, can_socket.hpp) and VirtualCanBus (in-memory, can_virtual.hpp).
// Drivers see only CanBus; tests and emulators use the virtual bus, hardware uses SocketCAN.
//
// One CanBus per driver instance: each driver owns its endpoint/socket and installs filters for
// the IDs it listens to, so two drivers never steal each other's frames (e.g. two MF4005 axes
// on one physical bus = two sockets on can1, each filtered on its own reply ID).

#include <array>
#include <cstdint>
#include <span>

namespace openmaster::devices {

namespace can_flags {
inline constexpr uint8_t kExtended = 1U << 0;  // 29-bit identifier
inline constexpr uint8_t kRtr = 1U << 1;       // remote transmission request
inline constexpr uint8_t kError = 1U << 2;     // error frame (id = error class bits)
}  // namespace can_flags

inline constexpr uint32_t kCanStandardIdMask = 0x7FF;
inline constexpr uint32_t kCanExtendedIdMask = 0x1FFFFFFF;

struct CanFrame {
  uint32_t id = 0;    // identifier without flag bits (11 or 29 bit)
  uint8_t dlc = 0;    // data length, 0…8
  uint8_t flags = 0;  // can_flags bits
  std::array<uint8_t, 8> data{};
  int64_t stamp_ns = 0;  // receive time on the host clock (kernel stamp when available), ns

  [[nodiscard]] bool extended() const { return (flags & can_flags::kExtended) != 0; }
  [[nodiscard]] bool rtr() const { return (flags & can_flags::kRtr) != 0; }
  [[nodiscard]] bool error() const { return (flags & can_flags::kError) != 0; }
  // A plain standard data frame with exactly `length` bytes (what every protocol here uses).
  [[nodiscard]] bool is_standard_data(uint8_t length) const {
    return flags == 0 && dlc == length && id <= kCanStandardIdMask;
  }
};

// Builds a standard data frame with DLC 8.
CanFrame make_frame(uint32_t id, std::array<uint8_t, 8> data);

// Acceptance filter: a frame passes when (frame.id & mask) == (id & mask) and its
// standard/extended kind matches. Error frames are never filtered (they carry bus state).
struct CanFilter {
  uint32_t id = 0;
  uint32_t mask = kCanStandardIdMask;
  bool extended = false;
};
[[nodiscard]] bool can_filter_match(std::span<const CanFilter> filters, const CanFrame& f);

enum class CanBusState : uint8_t {
  kErrorActive,   // normal
  kErrorWarning,  // error counters ≥ 96
  kErrorPassive,  // error counters ≥ 128
  kBusOff,        // controller left the bus; needs a restart (kernel restart-ms or ip link)
  kDown,          // interface down / socket closed
};
const char* can_bus_state_name(CanBusState s);

struct CanBusStats {
  uint64_t tx_frames = 0;     // frames accepted for transmission
  uint64_t tx_dropped = 0;    // send() refused: queue full, bus off or down
  uint64_t rx_frames = 0;     // frames delivered by receive()
  uint64_t rx_overruns = 0;   // frames lost because the receive queue was full
  uint64_t error_frames = 0;  // error frames seen
  uint64_t bus_off_count = 0;
  uint64_t restarts = 0;
};

class CanBus {
 public:
  virtual ~CanBus() = default;
  [[nodiscard]] virtual const char* name() const noexcept = 0;
  // Queues one frame. RT-safe: never blocks, never allocates; false when it could not be queued
  // (counted in stats().tx_dropped).
  [[nodiscard]] virtual bool send(const CanFrame& frame) noexcept = 0;
  // Pops the next received frame that passes the filters. RT-safe; false when none is pending.
  [[nodiscard]] virtual bool receive(CanFrame& out) noexcept = 0;
  // Setup only (blocks): waits up to timeout_ns for the next frame.
  [[nodiscard]] virtual bool wait_receive(CanFrame& out, int64_t timeout_ns) = 0;
  // Setup only: replaces the acceptance filters (empty = accept everything).
  virtual void set_filters(std::span<const CanFilter> filters) = 0;
  [[nodiscard]] virtual CanBusState bus_state() const noexcept = 0;
  [[nodiscard]] virtual CanBusStats stats() const noexcept = 0;
};

}  // namespace openmaster::devices
