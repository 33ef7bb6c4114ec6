#pragma once
// Decoder of the Linux evdev byte stream (struct input_event records) for one key: turns
// EV_KEY records with the configured code into press/release levels. Handles records split
// across reads (fixed carry buffer), ignores other types/codes and autorepeat (value 2), counts
// malformed values, and flags SYN_DROPPED (the kernel dropped events: the reader must resync
// the key state). No allocation.

#include <linux/input.h>

#include <array>
#include <cstddef>
#include <cstdint>

namespace openmaster::devices {

struct EvdevKeyEvent {
  int64_t event_time_ns = 0;  // timestamp inside the record (kernel clock), ns
  bool pressed = false;
};

struct EvdevCounters {
  uint64_t records = 0;
  uint64_t key_events = 0;  // press/release of our key
  uint64_t ignored = 0;     // other types/codes, autorepeat
  uint64_t malformed = 0;   // our key with a value other than 0/1/2
  uint64_t dropped = 0;     // SYN_DROPPED seen
};

class EvdevDecoder {
 public:
  static constexpr std::size_t kRecordSize = sizeof(struct input_event);

  explicit EvdevDecoder(uint16_t key_code) : key_code_(key_code) {}

  // Feeds raw bytes; calls on_key(EvdevKeyEvent) per press/release of the key and
  // on_dropped() per SYN_DROPPED.
  template <class K, class D>
  void feed(const uint8_t* data, std::size_t n, K&& on_key, D&& on_dropped) {
    for (std::size_t i = 0; i < n; ++i) {
      carry_[len_++] = data[i];
      if (len_ == kRecordSize) {
        len_ = 0;
        handle(on_key, on_dropped);
      }
    }
  }
  void reset() { len_ = 0; }
  [[nodiscard]] const EvdevCounters& counters() const { return counters_; }
  [[nodiscard]] uint16_t key_code() const { return key_code_; }

 private:
  template <class K, class D>
  void handle(K& on_key, D& on_dropped) {
    struct input_event ev;
    static_assert(sizeof(ev) == kRecordSize);
    __builtin_memcpy(&ev, carry_.data(), kRecordSize);
    ++counters_.records;
    if (ev.type == EV_SYN && ev.code == SYN_DROPPED) {
      ++counters_.dropped;
      on_dropped();
      return;
    }
    if (ev.type != EV_KEY || ev.code != key_code_) {
      ++counters_.ignored;
      return;
    }
    if (ev.value == 2) {
      ++counters_.ignored;
      return;
    }
    if (ev.value != 0 && ev.value != 1) {
      ++counters_.malformed;
      return;
    }
    ++counters_.key_events;
    EvdevKeyEvent k;
    // unsigned arithmetic: a corrupt record with a huge time wraps instead of overflowing
    k.event_time_ns =
        static_cast<int64_t>(static_cast<uint64_t>(ev.input_event_sec) * 1'000'000'000ULL +
                             static_cast<uint64_t>(ev.input_event_usec) * 1000ULL);
    k.pressed = ev.value == 1;
    on_key(k);
  }

  uint16_t key_code_;
  std::array<uint8_t, kRecordSize> carry_{};
  std::size_t len_ = 0;
  EvdevCounters counters_{};
};

}  // namespace openmaster::devices
