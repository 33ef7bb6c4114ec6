#pragma once
// Feedback ages that discount the host's own absence, for the drivers' watchdogs (RT-safe,
// header-only, no allocation).
//
// A watchdog asks "has the device been silent for longer than its limit?". Measured on the wall
// clock alone, a stall of the host itself (a virtual machine can pause for 10–30 ms several times
// a minute; a real-time host can be held up by an SMI or a page fault) makes every stream look as
// old as the stall, though the host was not there to see the device: the device's frames were
// paused with it (same machine) or are still queued in the adapter. HostAbsence counts, per read(),
// how much the gap since the previous read exceeded `gap_ns` (the longest gap a running loop
// makes), and a WatchedStream's age is its wall age minus the absence accumulated since its frame
// last changed. A device silent while the host runs trips exactly as on the wall clock; one silent
// across a host stall trips `limit` of running time after its last frame. A host that is always
// late still trips: each read counts at most `gap_ns`.

#include <algorithm>
#include <cstdint>
#include <limits>

namespace openmaster::devices {

class HostAbsence {
 public:
  // At activation: nothing absent yet, the next gap counts from now.
  void start(int64_t now_ns, int64_t gap_ns) noexcept {
    gap_ns_ = gap_ns;
    last_read_ns_ = now_ns;
    absent_ns_ = 0;
  }
  // Once per read, after the streams were noted: adds this read's excess gap.
  void tick(int64_t now_ns) noexcept {
    const int64_t gap = now_ns - last_read_ns_;
    if (gap > gap_ns_) absent_ns_ += gap - gap_ns_;
    last_read_ns_ = now_ns;
  }
  [[nodiscard]] int64_t absent_ns() const noexcept { return absent_ns_; }

 private:
  int64_t gap_ns_ = 0;
  int64_t last_read_ns_ = 0;
  int64_t absent_ns_ = 0;
};

// One feedback stream, identified by the stamp of its newest frame.
class WatchedStream {
 public:
  void start(int64_t stamp_ns) noexcept {
    stamp_ns_ = stamp_ns;
    absent_at_ns_ = 0;
  }
  // Before HostAbsence::tick(): a new frame remembers the absence so far (a frame queued before a
  // stall and drained after it is discounted that stall).
  void note(int64_t stamp_ns, const HostAbsence& host) noexcept {
    if (stamp_ns != stamp_ns_) {
      stamp_ns_ = stamp_ns;
      absent_at_ns_ = host.absent_ns();
    }
  }
  // Running-time age at now_ns of the newest frame, or of floor_ns if later (a stream not seen
  // since activation counts from it).
  [[nodiscard]] int64_t age_ns(int64_t now_ns, int64_t floor_ns,
                               const HostAbsence& host) const noexcept {
    return now_ns - std::max(stamp_ns_, floor_ns) - (host.absent_ns() - absent_at_ns_);
  }

 private:
  int64_t stamp_ns_ = std::numeric_limits<int64_t>::min();
  int64_t absent_at_ns_ = 0;
};

}  // namespace openmaster::devices
