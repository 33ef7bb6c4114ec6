#pragma once
// In-process transport: one direction of one topic, carrying the same bytes that go on the wire
// (so the receiver runs the same decode and validation as over DDS). A configurable latency
// models the link in simulated time. Lock-free (SPSC ring), no allocation after construction:
// publish on the producer's thread, deliver on the consumer's.

#include <array>
#include <cstdint>
#include <cstring>
#include <span>

#include "core/spsc_ring.hpp"

namespace openmaster::link {

inline constexpr std::size_t kInprocMaxBytes = 192;

struct WireSample {
  int64_t publish_ns = 0;  // sender clock at publication, ns
  uint32_t size = 0;       // bytes used
  std::array<uint8_t, kInprocMaxBytes> bytes{};
};

struct InprocStats {
  uint64_t published = 0;
  uint64_t delivered = 0;
  uint64_t dropped_full = 0;      // ring full at publication
  uint64_t dropped_oversize = 0;  // payload larger than kInprocMaxBytes
};

class InprocChannel {
 public:
  explicit InprocChannel(int64_t latency_ns = 0) : latency_ns_(latency_ns) {}

  // Producer side. Never blocks; false (and counted) when the ring is full or the payload is
  // too large.
  bool publish(std::span<const uint8_t> bytes, int64_t now_ns) noexcept {
    if (bytes.size() > kInprocMaxBytes) {
      ++stats_.dropped_oversize;
      return false;
    }
    WireSample s;
    s.publish_ns = now_ns;
    s.size = static_cast<uint32_t>(bytes.size());
    std::memcpy(s.bytes.data(), bytes.data(), bytes.size());
    if (!ring_.try_push(s)) {
      ++stats_.dropped_full;
      return false;
    }
    ++stats_.published;
    return true;
  }

  // Consumer side: hands every sample due by now_ns (publish + latency) to
  // on_sample(std::span<const uint8_t>, int64_t publish_ns), oldest first. Returns the count.
  template <typename F>
  int deliver(int64_t now_ns, F&& on_sample) noexcept {
    int n = 0;
    while (const WireSample* s = ring_.peek()) {
      if (s->publish_ns + latency_ns_ > now_ns) break;
      on_sample(std::span<const uint8_t>(s->bytes.data(), s->size), s->publish_ns);
      WireSample done;
      ring_.try_pop(done);
      ++n;
      ++stats_.delivered;
    }
    return n;
  }

  void set_latency_ns(int64_t latency_ns) { latency_ns_ = latency_ns; }
  [[nodiscard]] int64_t latency_ns() const { return latency_ns_; }
  [[nodiscard]] const InprocStats& stats() const { return stats_; }

 private:
  int64_t latency_ns_;
  InprocStats stats_;
  core::SpscRing<WireSample, 1024> ring_;
};

}  // namespace openmaster::link
