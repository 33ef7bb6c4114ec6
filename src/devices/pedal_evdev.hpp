#pragma once
// USB foot pedal read through evdev (implements ClutchPedal). The reader takes a device path
// (/dev/input/by-id/…-event-kbd) or an already open fd (a pipe from the pedal emulator).
//
// poll() (RT-safe): when no transition is queued it does one non-blocking read() of every
// complete input_event record available, decodes the configured key, and pops the next edge.
// Timestamps: on a real evdev node the driver switches the event clock to CLOCK_MONOTONIC
// (EVIOCSCLOCKID) and uses the kernel's event time; on other fds it uses the host clock at read.
// Debounce (optional, debounce_ms > 0): an edge is reported only after the level stayed put for
// debounce_ms; 0 (default) reports every raw edge (the leader's clutch logic debounces).
// Device loss (EOF, ENODEV, EIO): the pedal reads as released — a queued release edge is
// emitted if it was pressed — and the state becomes Fault(kLost); clear_fault() reopens the path.
// SYN_DROPPED: the key level is re-read with EVIOCGKEY (evdev nodes only).

#include <array>
#include <string>

#include "core/clock.hpp"
#include "devices/clutch_pedal.hpp"
#include "devices/pedal_evdev_decoder.hpp"

namespace openmaster::devices {

struct EvdevPedalConfig {
  std::string name = "pedal";
  std::string path = "/dev/input/by-id/usb-PCsensor_FootSwitch-event-kbd";
  int key_code = 48;    // linux/input-event-codes.h code the pedal sends (48 = KEY_B); see evtest
  int debounce_ms = 0;  // 0 = raw edges, ms
  bool grab = false;    // EVIOCGRAB: keep the key press away from the desktop
  template <class V>
  void visit(V& v) {
    v("name", name);
    v("path", path);
    v("key_code", key_code);
    v("debounce_ms", debounce_ms);
    v("grab", grab);
  }
};

namespace pedal_fault {
inline constexpr uint32_t kLost = 1;
}

class EvdevPedal final : public ClutchPedal {
 public:
  EvdevPedal(EvdevPedalConfig config, const core::Clock& clock);
  // Reads from `fd` (takes ownership) instead of opening config.path.
  EvdevPedal(EvdevPedalConfig config, const core::Clock& clock, int fd);
  ~EvdevPedal() override;
  EvdevPedal(const EvdevPedal&) = delete;
  EvdevPedal& operator=(const EvdevPedal&) = delete;

  const char* name() const noexcept override { return config_.name.c_str(); }
  void configure() override;
  void activate() override;
  void deactivate() noexcept override;
  [[nodiscard]] DeviceState state() const noexcept override { return state_; }
  [[nodiscard]] Fault fault() const noexcept override { return fault_; }
  bool clear_fault() noexcept override;
  [[nodiscard]] bool poll(PedalEvent& out) noexcept override;
  [[nodiscard]] bool pressed() const noexcept override { return reported_; }

  [[nodiscard]] const EvdevCounters& counters() const { return decoder_.counters(); }
  [[nodiscard]] bool is_evdev() const { return is_evdev_; }

 private:
  void pump() noexcept;
  void raw_level(bool pressed, int64_t stamp_ns) noexcept;
  void push(bool pressed, int64_t stamp_ns) noexcept;
  void lose() noexcept;
  bool open_path();
  void resync() noexcept;

  EvdevPedalConfig config_;
  const core::Clock& clock_;
  int fd_ = -1;
  bool fd_given_ = false;
  bool is_evdev_ = false;
  DeviceState state_ = DeviceState::kUnconfigured;
  Fault fault_{};
  EvdevDecoder decoder_;
  bool raw_ = false;       // latest raw level
  bool reported_ = false;  // level last reported through poll()
  bool pending_ = false;   // debounce: raw differs from reported since pending_since_
  int64_t pending_since_ns_ = 0;
  std::array<PedalEvent, 64> queue_{};
  std::size_t q_head_ = 0, q_size_ = 0;
  uint64_t queue_overflows_ = 0;
};

}  // namespace openmaster::devices
