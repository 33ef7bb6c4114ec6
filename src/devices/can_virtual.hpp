#pragma once
// In-memory CAN bus for tests and emulators. One VirtualCanBus is the medium; open() gives
// endpoints (CanBus) that see every frame sent by the other endpoints, in send order, like
// SocketCAN sockets with loopback on and own-message reception off. Deterministic: delivery
// happens inside send(), so a frame is in every receiving queue when send() returns, and
// listeners (emulators) run synchronously in the sender's thread.
//
// Thread-safe (a bus mutex serialises delivery). Each endpoint owns a fixed ring sized at open();
// after setup no frame allocates. Opening/closing endpoints is setup (not while traffic flows).
//
// Fault injection: set_down(true) makes every send fail (bus unplugged / down).

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "devices/can_bus.hpp"

namespace openmaster::devices {

class VirtualCanBus;

// Called synchronously for every frame that passes an endpoint's filters (sender's thread).
// A listener may send frames from inside on_frame (replies); it must not open/close endpoints.
class CanListener {
 public:
  virtual ~CanListener() = default;
  virtual void on_frame(const CanFrame& frame) noexcept = 0;
};

class VirtualCanEndpoint final : public CanBus {
 public:
  ~VirtualCanEndpoint() override;
  VirtualCanEndpoint(const VirtualCanEndpoint&) = delete;
  VirtualCanEndpoint& operator=(const VirtualCanEndpoint&) = delete;

  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }
  [[nodiscard]] bool send(const CanFrame& frame) noexcept override;
  [[nodiscard]] bool receive(CanFrame& out) noexcept override;
  [[nodiscard]] bool wait_receive(CanFrame& out, int64_t timeout_ns) override;
  void set_filters(std::span<const CanFilter> filters) override;
  [[nodiscard]] CanBusState bus_state() const noexcept override;
  [[nodiscard]] CanBusStats stats() const noexcept override;

  // Frames that pass the filters go to `listener` instead of the receive queue (setup only;
  // nullptr restores queueing). The listener must outlive the endpoint or be reset first.
  void set_listener(CanListener* listener);
  [[nodiscard]] std::size_t pending() const;

 private:
  friend class VirtualCanBus;
  VirtualCanEndpoint(VirtualCanBus& bus, std::string name, std::size_t capacity);
  // Called by the bus with the bus mutex held; returns true when the listener must be called.
  bool accept(const CanFrame& frame);

  VirtualCanBus& bus_;
  std::string name_;
  std::vector<CanFilter> filters_;
  CanListener* listener_ = nullptr;
  mutable std::mutex mutex_;  // guards the ring
  std::condition_variable cv_;
  std::vector<CanFrame> ring_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  std::atomic<uint64_t> tx_frames_{0};
  std::atomic<uint64_t> tx_dropped_{0};
  std::atomic<uint64_t> rx_frames_{0};
  std::atomic<uint64_t> rx_overruns_{0};
};

class VirtualCanBus {
 public:
  // `clock` stamps every frame at send time (use the session clock: SimClock in simulation).
  explicit VirtualCanBus(const core::Clock& clock, std::string name = "vcan");
  VirtualCanBus(const VirtualCanBus&) = delete;
  VirtualCanBus& operator=(const VirtualCanBus&) = delete;
  ~VirtualCanBus();

  // Setup: a new endpoint with a receive queue of `queue_capacity` frames.
  std::unique_ptr<VirtualCanEndpoint> open(const std::string& endpoint_name,
                                           std::size_t queue_capacity = 4096);
  void set_down(bool down) { down_.store(down); }
  [[nodiscard]] bool down() const { return down_.load(); }
  [[nodiscard]] const std::string& name() const { return name_; }
  [[nodiscard]] uint64_t frames_on_bus() const { return frames_.load(); }

 private:
  friend class VirtualCanEndpoint;
  bool deliver(const VirtualCanEndpoint& from, CanFrame frame) noexcept;
  void detach(VirtualCanEndpoint* endpoint);

  const core::Clock& clock_;
  std::string name_;
  std::recursive_mutex mutex_;  // recursive: listeners may reply from inside delivery
  std::vector<VirtualCanEndpoint*> endpoints_;
  std::atomic<bool> down_{false};
  std::atomic<uint64_t> frames_{0};
};

}  // namespace openmaster::devices
