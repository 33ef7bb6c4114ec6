#pragma once
// Grasp normalisation and clutch debounce (DESIGN.md §5 "Grasp"), no allocation per update.

#include <cstdint>

#include "devices/clutch_pedal.hpp"
#include "devices/grasp_sensor.hpp"
#include "leader/config.hpp"

namespace openmaster::leader {

enum class GraspFault : uint8_t { kNone, kNoSample, kStale, kNonFinite, kOutOfRange };
const char* grasp_fault_name(GraspFault f);

struct GraspStatus {
  double grasp = 0.0;      // 0 open … 1 closed (last valid value while not ok)
  double angle_deg = 0.0;  // signed cumulative (unwrapped) shaft angle, deg
  bool ok = false;         // sample fresh, finite and within the calibrated range + margin
  GraspFault fault = GraspFault::kNoSample;
  int64_t stamp_ns = -1;  // stamp of the sample used, ns
};

// Unwraps the 0/360 seam into a cumulative angle (the first sample is placed on the branch
// nearest the calibrated range), applies sign and open/closed calibration and clamps to [0, 1].
class GraspNormalizer {
 public:
  explicit GraspNormalizer(const GraspConfig& config);  // throws core::ConfigError

  // has_sample: GraspSensor::read() returned true. now_ns: cycle time.
  const GraspStatus& update(const devices::GraspSample& sample, bool has_sample,
                            int64_t now_ns) noexcept;

  // Resolution: one sensor count in percent of the open→closed travel (paper: 0.45 %).
  [[nodiscard]] double resolution_percent_per_count() const;
  [[nodiscard]] const GraspStatus& status() const { return status_; }

 private:
  GraspConfig config_;
  GraspStatus status_;
  bool unwrapped_ = false;
  double cumulative_deg_ = 0.0;
  double last_raw_deg_ = 0.0;
  int64_t last_stamp_ns_ = -1;
};

enum class ClutchFault : uint8_t { kNone, kStale, kAwaitRelease };
const char* clutch_fault_name(ClutchFault f);

struct ClutchStatus {
  bool engaged = false;      // debounced: true = following
  bool raw_pressed = false;  // last raw level
  bool ok = false;           // pedal heard from within stale_after_s
  ClutchFault fault = ClutchFault::kStale;
  int64_t changed_ns = -1;   // time of the last debounced change, ns
  uint32_t transitions = 0;  // debounced engagement changes since start
};

// Debounces stamped raw pedal edges: a level counts once it was stable for debounce_s.
// Stale pedal (not heard from within stale_after_s) → released; after that, with
// release_after_fault, a pedal still held down must be released once before it engages again.
class ClutchDebouncer {
 public:
  explicit ClutchDebouncer(const ClutchConfig& config);

  // Raw edges in arrival order (ClutchPedal::poll()).
  void push(const devices::PedalEvent& event) noexcept;
  // alive_ns: last time the pedal device was known alive (event, read or heartbeat), −1 never.
  const ClutchStatus& update(int64_t now_ns, int64_t alive_ns) noexcept;
  [[nodiscard]] const ClutchStatus& status() const { return status_; }

 private:
  ClutchConfig config_;
  ClutchStatus status_;
  bool have_level_ = false;
  bool level_pressed_ = false;
  int64_t level_since_ns_ = -1;
  bool debounced_pressed_ = false;
  bool await_release_ = false;
};

}  // namespace openmaster::leader
