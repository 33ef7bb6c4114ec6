#include "devices/can_virtual.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <stdexcept>

namespace openmaster::devices {

VirtualCanEndpoint::VirtualCanEndpoint(VirtualCanBus& bus, std::string name, std::size_t capacity)
    : bus_(bus), name_(std::move(name)), ring_(capacity) {
  filters_.reserve(16);
}

VirtualCanEndpoint::~VirtualCanEndpoint() { bus_.detach(this); }

bool VirtualCanEndpoint::send(const CanFrame& frame) noexcept {
  if (frame.dlc > 8 || bus_.down()) {
    tx_dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  tx_frames_.fetch_add(1, std::memory_order_relaxed);
  return bus_.deliver(*this, frame);
}

bool VirtualCanEndpoint::accept(const CanFrame& frame) {
  if (!can_filter_match(filters_, frame)) return false;
  if (listener_ != nullptr) return true;
  {
    std::lock_guard lock(mutex_);
    if (size_ == ring_.size()) {
      rx_overruns_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    ring_[(head_ + size_) % ring_.size()] = frame;
    ++size_;
  }
  cv_.notify_one();
  return false;
}

bool VirtualCanEndpoint::receive(CanFrame& out) noexcept {
  std::lock_guard lock(mutex_);
  if (size_ == 0) return false;
  out = ring_[head_];
  head_ = (head_ + 1) % ring_.size();
  --size_;
  rx_frames_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool VirtualCanEndpoint::wait_receive(CanFrame& out, int64_t timeout_ns) {
  std::unique_lock lock(mutex_);
  if (!cv_.wait_for(lock, std::chrono::nanoseconds(std::max<int64_t>(timeout_ns, 0)),
                    [this] { return size_ > 0; })) {
    return false;
  }
  out = ring_[head_];
  head_ = (head_ + 1) % ring_.size();
  --size_;
  rx_frames_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

void VirtualCanEndpoint::set_filters(std::span<const CanFilter> filters) {
  std::lock_guard bus_lock(bus_.mutex_);
  filters_.assign(filters.begin(), filters.end());
}

void VirtualCanEndpoint::set_listener(CanListener* listener) {
  std::lock_guard bus_lock(bus_.mutex_);
  listener_ = listener;
}

std::size_t VirtualCanEndpoint::pending() const {
  std::lock_guard lock(mutex_);
  return size_;
}

CanBusState VirtualCanEndpoint::bus_state() const noexcept {
  return bus_.down() ? CanBusState::kDown : CanBusState::kErrorActive;
}

CanBusStats VirtualCanEndpoint::stats() const noexcept {
  CanBusStats s;
  s.tx_frames = tx_frames_.load(std::memory_order_relaxed);
  s.tx_dropped = tx_dropped_.load(std::memory_order_relaxed);
  s.rx_frames = rx_frames_.load(std::memory_order_relaxed);
  s.rx_overruns = rx_overruns_.load(std::memory_order_relaxed);
  return s;
}

VirtualCanBus::VirtualCanBus(const core::Clock& clock, std::string name)
    : clock_(clock), name_(std::move(name)) {
  endpoints_.reserve(32);
}

VirtualCanBus::~VirtualCanBus() {
  std::lock_guard lock(mutex_);
  if (!endpoints_.empty()) {
    // Endpoints hold a reference to the bus; outliving it is a programming error we survive.
    endpoints_.clear();
  }
}

std::unique_ptr<VirtualCanEndpoint> VirtualCanBus::open(const std::string& endpoint_name,
                                                        std::size_t queue_capacity) {
  if (queue_capacity == 0) {
    throw std::invalid_argument("VirtualCanBus " + name_ + ": endpoint '" + endpoint_name +
                                "' needs a queue capacity > 0");
  }
  std::unique_ptr<VirtualCanEndpoint> ep(
      new VirtualCanEndpoint(*this, name_ + "/" + endpoint_name, queue_capacity));
  std::lock_guard lock(mutex_);
  endpoints_.push_back(ep.get());
  return ep;
}

void VirtualCanBus::detach(VirtualCanEndpoint* endpoint) {
  std::lock_guard lock(mutex_);
  endpoints_.erase(std::remove(endpoints_.begin(), endpoints_.end(), endpoint), endpoints_.end());
}

bool VirtualCanBus::deliver(const VirtualCanEndpoint& from, CanFrame frame) noexcept {
  frame.stamp_ns = clock_.now_ns();
  std::lock_guard lock(mutex_);
  frames_.fetch_add(1, std::memory_order_relaxed);
  // Listeners may send (recursively) from inside on_frame, which can only append to
  // endpoints_ under open() — not allowed during traffic — so indexing stays valid.
  for (std::size_t i = 0; i < endpoints_.size(); ++i) {
    VirtualCanEndpoint* ep = endpoints_[i];
    if (ep == &from) continue;
    if (ep->accept(frame)) ep->listener_->on_frame(frame);
  }
  return true;
}

}  // namespace openmaster::devices
