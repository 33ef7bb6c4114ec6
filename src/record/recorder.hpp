#pragma once
// Recorder: takes messages from control loops through lock-free rings and writes them to an MCAP
// file on its own thread, so the loops never wait for the disk.
//
//   Recorder rec(path, catalogue);                 // opens the file (setup: may throw)
//   uint16_t js = rec.add_ros2_channel("/right/measured_js", "sensor_msgs/msg/JointState");
//   RecordLane& lane = rec.add_lane();             // one lane per producer thread
//   rec.start();
//   ... in the 200 Hz loop:  lane.push(js, seq, t_ns, t_ns, bytes);   // never blocks/allocates
//   rec.stop();                                    // drains every lane, writes summary, closes
//
// A lane is a single-producer/single-consumer ring of fixed-size slots (kRecordSlotPayload bytes
// of payload each). push() fails — and counts the drop — when the ring is full or the payload too
// large; nothing else can make it fail. Channels and lanes may be added before and after start().

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "core/spsc_ring.hpp"
#include "record/cdr.hpp"
#include "record/mcap_writer.hpp"
#include "record/ros_msgs.hpp"
#include "record/schema_catalogue.hpp"

namespace openmaster::record {

inline constexpr std::size_t kRecordSlotPayload = 1000;  // bytes of serialized message per slot

// One queued message (fixed size: copies never allocate).
struct RecordSlot {
  uint16_t channel_id = 0;
  uint16_t size = 0;  // payload bytes used
  uint32_t sequence = 0;
  int64_t log_time_ns = 0;
  int64_t publish_time_ns = 0;
  std::array<uint8_t, kRecordSlotPayload> bytes{};
};

inline constexpr std::size_t kDefaultLaneCapacity = 4096;  // slots (≈ 4 MiB per lane)

class RecordLane {
 public:
  using Ring = core::SpscRing<RecordSlot, kDefaultLaneCapacity>;

  // Producer side: copies `payload` into the ring. Returns false (drop counted) when full or when
  // payload is larger than kRecordSlotPayload. Never blocks, never allocates.
  bool push(uint16_t channel_id, uint32_t sequence, int64_t log_time_ns, int64_t publish_time_ns,
            std::span<const uint8_t> payload) noexcept {
    pushed_.fetch_add(1, std::memory_order_relaxed);
    if (payload.size() > kRecordSlotPayload) {
      oversize_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    scratch_.channel_id = channel_id;
    scratch_.size = static_cast<uint16_t>(payload.size());
    scratch_.sequence = sequence;
    scratch_.log_time_ns = log_time_ns;
    scratch_.publish_time_ns = publish_time_ns;
    if (!payload.empty()) std::memcpy(scratch_.bytes.data(), payload.data(), payload.size());
    return ring_.try_push(scratch_);
  }

  // Producer side: CDR-encodes `message` (any type with an encode(CdrWriter&, const Msg&)
  // overload, e.g. those in ros_msgs.hpp) straight into the staging slot and queues it.
  template <typename Msg>
  bool push_message(uint16_t channel_id, uint32_t sequence, int64_t log_time_ns,
                    int64_t publish_time_ns, const Msg& message) noexcept {
    using ros::encode;
    pushed_.fetch_add(1, std::memory_order_relaxed);
    CdrWriter w(std::span<uint8_t>(scratch_.bytes));
    encode(w, message);
    const std::size_t n = w.finish();
    if (n == 0) {
      oversize_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    scratch_.channel_id = channel_id;
    scratch_.size = static_cast<uint16_t>(n);
    scratch_.sequence = sequence;
    scratch_.log_time_ns = log_time_ns;
    scratch_.publish_time_ns = publish_time_ns;
    return ring_.try_push(scratch_);
  }

  [[nodiscard]] uint64_t pushed() const noexcept { return pushed_.load(std::memory_order_relaxed); }
  // Dropped because the ring was full.
  [[nodiscard]] uint64_t dropped_full() const noexcept { return ring_.dropped(); }
  [[nodiscard]] uint64_t dropped_oversize() const noexcept {
    return oversize_.load(std::memory_order_relaxed);
  }
  [[nodiscard]] std::size_t queued() const noexcept { return ring_.size(); }

  // Consumer side (the recorder thread).
  bool pop(RecordSlot& out) noexcept { return ring_.try_pop(out); }

 private:
  Ring ring_;
  RecordSlot scratch_;  // producer-owned staging slot
  std::atomic<uint64_t> pushed_{0};
  std::atomic<uint64_t> oversize_{0};
};

struct RecorderOptions {
  McapWriterOptions writer;
  int64_t idle_sleep_ns = 1'000'000;  // writer thread sleep when every lane is empty, ns
  // Write the open chunk at least this often (wall clock), ns; 0: only when full (then chunk
  // boundaries, and so the file bytes, depend only on the messages: deterministic sessions).
  int64_t flush_interval_ns = 1'000'000'000;

  template <class V>
  void visit(V& v) {
    v("writer", writer);
    v("idle_sleep_ns", idle_sleep_ns);
    v("flush_interval_ns", flush_interval_ns);
  }
};

struct RecorderStats {
  uint64_t pushed = 0;            // push() calls over every lane
  uint64_t written = 0;           // messages written to the file
  uint64_t dropped_full = 0;      // lost: ring full
  uint64_t dropped_oversize = 0;  // lost: payload larger than a slot
  uint64_t write_errors = 0;      // lost: the writer failed (disk full, …); see last_error
  std::string last_error;
  [[nodiscard]] uint64_t dropped() const { return dropped_full + dropped_oversize + write_errors; }
};

class Recorder {
 public:
  Recorder(const std::filesystem::path& path, SchemaCatalogue catalogue,
           RecorderOptions options = {})
      : catalogue_(std::move(catalogue)), options_(std::move(options)) {
    writer_.open(path, options_.writer);
  }
  ~Recorder() {
    try {
      stop();
    } catch (...) {  // NOLINT(bugprone-empty-catch): stop() already recorded the error
    }
  }
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  uint16_t add_ros2_channel(std::string_view topic, std::string_view type,
                            const Ros2Qos& qos = {}) {
    std::lock_guard lock(mutex_);
    return writer_.add_ros2_channel(topic, type, catalogue_, qos);
  }
  uint16_t add_channel(std::string_view topic, std::string_view message_encoding,
                       std::string_view schema_name, std::string_view schema_encoding,
                       std::string_view schema_data, const StringMap& metadata = {}) {
    std::lock_guard lock(mutex_);
    const uint16_t s = writer_.add_schema(schema_name, schema_encoding, schema_data);
    return writer_.add_channel(topic, message_encoding, s, metadata);
  }
  void add_metadata(std::string_view name, const StringMap& metadata) {
    std::lock_guard lock(mutex_);
    writer_.add_metadata(name, metadata);
  }
  // A new lane for one producer thread. The reference stays valid until the Recorder dies.
  RecordLane& add_lane() {
    std::lock_guard lock(mutex_);
    lanes_.push_back(std::make_unique<RecordLane>());
    return *lanes_.back();
  }

  void start() {
    if (thread_.joinable()) return;
    running_.store(true, std::memory_order_release);
    thread_ = std::thread([this] { run(); });
  }

  // Stops the thread after draining every lane, then writes the summary and closes the file.
  // Throws McapWriteError if closing fails.
  void stop() {
    running_.store(false, std::memory_order_release);
    if (thread_.joinable()) thread_.join();
    std::lock_guard lock(mutex_);
    drain_locked();
    writer_.close();
  }

  [[nodiscard]] RecorderStats stats() const {
    std::lock_guard lock(mutex_);
    RecorderStats s;
    for (const auto& l : lanes_) {
      s.pushed += l->pushed();
      s.dropped_full += l->dropped_full();
      s.dropped_oversize += l->dropped_oversize();
    }
    s.written = written_;
    s.write_errors = write_errors_;
    s.last_error = last_error_;
    return s;
  }
  [[nodiscard]] const SchemaCatalogue& catalogue() const { return catalogue_; }
  [[nodiscard]] const std::filesystem::path& path() const { return writer_.path(); }

 private:
  void run() {
    auto last_flush = std::chrono::steady_clock::now();
    while (running_.load(std::memory_order_acquire)) {
      std::size_t n = 0;
      {
        std::lock_guard lock(mutex_);
        n = drain_locked();
        const auto now = std::chrono::steady_clock::now();
        if (options_.flush_interval_ns > 0 &&
            now - last_flush >= std::chrono::nanoseconds(options_.flush_interval_ns)) {
          flush_locked();
          last_flush = now;
        }
      }
      if (n == 0) std::this_thread::sleep_for(std::chrono::nanoseconds(options_.idle_sleep_ns));
    }
  }

  std::size_t drain_locked() {
    std::size_t n = 0;
    for (auto& lane : lanes_) {
      while (lane->pop(slot_)) {
        ++n;
        try {
          writer_.write(McapMessage{slot_.channel_id, slot_.sequence,
                                    static_cast<uint64_t>(slot_.log_time_ns),
                                    static_cast<uint64_t>(slot_.publish_time_ns),
                                    std::span<const uint8_t>(slot_.bytes.data(), slot_.size)});
          ++written_;
        } catch (const std::exception& e) {
          ++write_errors_;
          last_error_ = e.what();
        }
      }
    }
    return n;
  }
  void flush_locked() {
    try {
      writer_.flush();
    } catch (const std::exception& e) {
      ++write_errors_;
      last_error_ = e.what();
    }
  }

  SchemaCatalogue catalogue_;
  RecorderOptions options_;
  McapWriter writer_;
  mutable std::mutex mutex_;  // writer, lanes_ list; never taken by producers
  std::vector<std::unique_ptr<RecordLane>> lanes_;
  RecordSlot slot_;
  uint64_t written_ = 0;
  uint64_t write_errors_ = 0;
  std::string last_error_;
  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace openmaster::record
