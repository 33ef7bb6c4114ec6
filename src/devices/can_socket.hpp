#pragma once
// SocketCAN backend (Linux raw CAN sockets). Non-blocking socket bound to one interface, kernel
// receive timestamps (SO_TIMESTAMPNS, converted to CLOCK_MONOTONIC), hardware-independent
// acceptance filters (CAN_RAW_FILTER), error frames (CAN_RAW_ERR_FILTER) decoded into a bus
// state, bus-off and restart tracking.
//
// Bringing up the interface (once per boot, needs root; PiPER and MF4005 both run 1 Mbit/s):
//   sudo ip link set can0 type can bitrate 1000000 restart-ms 100
//   sudo ip link set can0 txqueuelen 1000
//   sudo ip link set can0 up
// `restart-ms` lets the kernel restart the controller after bus-off; the bus reports
// kBusOff until the kernel's "restarted" error frame arrives, then kErrorActive again.
// If the interface goes down (adapter unplugged) send() fails with kDown; reopen() (setup)
// opens a new socket once the interface is back.
//
// The frame conversion and error decoding are free functions in socketcan:: so they are
// unit-tested without a socket (the development kernel has no CAN support).

#include <linux/can.h>
#include <sys/socket.h>

#include <atomic>
#include <string>
#include <vector>

#include "devices/can_bus.hpp"

namespace openmaster::devices {

struct SocketCanConfig {
  // SocketCAN interface name; "slcan:PATH[@BITRATE]" names a USB-serial SLCAN adapter instead
  // (can_slcan.hpp; CanBusOpener in can_open.hpp picks the backend, the other fields then unused).
  std::string interface = "can0";
  bool kernel_timestamps = true;     // SO_TIMESTAMPNS on receive
  bool receive_error_frames = true;  // CAN_RAW_ERR_FILTER = all error classes
  int receive_buffer_bytes = 0;      // SO_RCVBUF (0 = kernel default), bytes
  template <class V>
  void visit(V& v) {
    v("interface", interface);
    v("kernel_timestamps", kernel_timestamps);
    v("receive_error_frames", receive_error_frames);
    v("receive_buffer_bytes", receive_buffer_bytes);
  }
};

namespace socketcan {

// Kernel frame → CanFrame (flags from the CAN_EFF/RTR/ERR bits of can_id).
CanFrame from_kernel(const struct can_frame& k, int64_t stamp_ns);
// CanFrame → kernel frame (DLC clamped to 8).
struct can_frame to_kernel(const CanFrame& f);

// What one error frame says (linux/can/error.h).
struct ErrorInfo {
  bool bus_off = false;
  bool restarted = false;
  bool tx_timeout = false;
  bool lost_arbitration = false;
  bool controller_problem = false;
  bool protocol_violation = false;
  bool transceiver_problem = false;
  bool no_ack = false;
  bool bus_error = false;
  bool rx_overflow = false;  // controller RX buffer overflow
  bool warning = false;      // RX/TX error counter reached warning level
  bool passive = false;      // RX/TX error counter reached passive level
  bool back_to_active = false;
  uint8_t tx_error_counter = 0;
  uint8_t rx_error_counter = 0;
};
ErrorInfo decode_error_frame(const CanFrame& f);

// Bus state after an error frame, starting from `current`.
CanBusState next_state(CanBusState current, const ErrorInfo& e);

// Receive timestamp from a recvmsg() control buffer (SCM_TIMESTAMPNS or SCM_TIMESTAMP), in
// CLOCK_REALTIME ns; −1 if none is present.
int64_t realtime_stamp_from_cmsg(const struct msghdr& msg);

}  // namespace socketcan

class SocketCanBus final : public CanBus {
 public:
  // Opens and binds the socket. Throws std::runtime_error naming the interface and the errno
  // text when the interface does not exist or the kernel has no CAN support.
  explicit SocketCanBus(SocketCanConfig config);
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  [[nodiscard]] const char* name() const noexcept override { return config_.interface.c_str(); }
  [[nodiscard]] bool send(const CanFrame& frame) noexcept override;
  [[nodiscard]] bool receive(CanFrame& out) noexcept override;
  [[nodiscard]] bool wait_receive(CanFrame& out, int64_t timeout_ns) override;
  void set_filters(std::span<const CanFilter> filters) override;
  [[nodiscard]] CanBusState bus_state() const noexcept override { return state_.load(); }
  [[nodiscard]] CanBusStats stats() const noexcept override;

  // Setup: closes and reopens the socket (after the interface came back). Throws like the ctor.
  void reopen();

 private:
  void open_socket();
  bool read_one(CanFrame& out) noexcept;
  void apply_filters();

  SocketCanConfig config_;
  int fd_ = -1;
  std::vector<CanFilter> filters_;
  std::atomic<CanBusState> state_{CanBusState::kDown};
  std::atomic<uint64_t> tx_frames_{0}, tx_dropped_{0}, rx_frames_{0}, rx_overruns_{0},
      error_frames_{0}, bus_off_count_{0}, restarts_{0};
  uint32_t last_drop_count_ = 0;  // SO_RXQ_OVFL counter
};

}  // namespace openmaster::devices
