#include "leader/grasp.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::leader {

const char* grasp_fault_name(GraspFault f) {
  switch (f) {
    case GraspFault::kNone:
      return "none";
    case GraspFault::kNoSample:
      return "no_sample";
    case GraspFault::kStale:
      return "stale";
    case GraspFault::kNonFinite:
      return "non_finite";
    case GraspFault::kOutOfRange:
      return "out_of_range";
  }
  return "?";
}

const char* clutch_fault_name(ClutchFault f) {
  switch (f) {
    case ClutchFault::kNone:
      return "none";
    case ClutchFault::kStale:
      return "stale";
    case ClutchFault::kAwaitRelease:
      return "await_release";
  }
  return "?";
}

namespace {
template <class T>
T checked(const T& part, T LeaderConfig::*member) {
  LeaderConfig whole;
  whole.*member = part;
  validate(whole, "leader");
  return part;
}
}  // namespace

GraspNormalizer::GraspNormalizer(const GraspConfig& config)
    : config_(checked(config, &LeaderConfig::grasp)) {}

double GraspNormalizer::resolution_percent_per_count() const {
  return 100.0 * (360.0 / config_.counts_per_rev) / (config_.closed_deg - config_.open_deg);
}

const GraspStatus& GraspNormalizer::update(const devices::GraspSample& sample, bool has_sample,
                                           int64_t now_ns) noexcept {
  const auto& c = config_;
  GraspFault fault = GraspFault::kNone;
  if (!has_sample || sample.stamp_ns < 0) {
    fault = GraspFault::kNoSample;
  } else if (!std::isfinite(sample.angle_deg) || sample.angle_deg < -360.0 ||
             sample.angle_deg > 720.0) {
    fault = GraspFault::kNonFinite;
  } else {
    if (sample.stamp_ns != last_stamp_ns_) {
      // A new sample: unwrap the raw angle.
      const double raw = sample.angle_deg;
      if (!unwrapped_) {
        // Place the first sample on the branch nearest the middle of the calibrated range.
        const double mid = 0.5 * (c.open_deg + c.closed_deg);
        const double signed_raw = c.sign * raw;
        cumulative_deg_ = signed_raw + 360.0 * std::round((mid - signed_raw) / 360.0);
        unwrapped_ = true;
      } else {
        double delta = raw - last_raw_deg_;
        delta -= 360.0 * std::round(delta / 360.0);
        cumulative_deg_ += c.sign * delta;
      }
      last_raw_deg_ = raw;
      last_stamp_ns_ = sample.stamp_ns;
    }
    if (static_cast<double>(now_ns - sample.stamp_ns) * 1e-9 > c.stale_after_s) {
      fault = GraspFault::kStale;
    } else if (cumulative_deg_ < c.open_deg - c.range_margin_deg ||
               cumulative_deg_ > c.closed_deg + c.range_margin_deg) {
      fault = GraspFault::kOutOfRange;
    }
  }
  status_.fault = fault;
  status_.ok = fault == GraspFault::kNone;
  status_.angle_deg = cumulative_deg_;
  if (status_.ok) {
    status_.grasp =
        std::clamp((cumulative_deg_ - c.open_deg) / (c.closed_deg - c.open_deg), 0.0, 1.0);
    status_.stamp_ns = sample.stamp_ns;
  }
  return status_;
}

ClutchDebouncer::ClutchDebouncer(const ClutchConfig& config)
    : config_(checked(config, &LeaderConfig::clutch)) {}

void ClutchDebouncer::push(const devices::PedalEvent& event) noexcept {
  if (have_level_ && event.pressed == level_pressed_) return;  // repeated level: no edge
  have_level_ = true;
  level_pressed_ = event.pressed;
  level_since_ns_ = event.stamp_ns;
  status_.raw_pressed = event.pressed;
}

const ClutchStatus& ClutchDebouncer::update(int64_t now_ns, int64_t alive_ns) noexcept {
  const auto& c = config_;
  const bool stale =
      alive_ns < 0 || static_cast<double>(now_ns - alive_ns) * 1e-9 > c.stale_after_s;
  if (have_level_ && static_cast<double>(now_ns - level_since_ns_) * 1e-9 >= c.debounce_s) {
    debounced_pressed_ = level_pressed_;
  }
  if (stale) {
    if (c.release_after_fault) await_release_ = true;
  } else if (await_release_ && debounced_pressed_ != c.pressed_engages) {
    await_release_ = false;  // the pedal reached its released level: may engage again
  }
  const bool engage_level = debounced_pressed_ == c.pressed_engages;
  const bool engaged = !stale && !await_release_ && engage_level;
  status_.ok = !stale;
  status_.fault = stale ? ClutchFault::kStale
                        : (await_release_ ? ClutchFault::kAwaitRelease : ClutchFault::kNone);
  if (engaged != status_.engaged) {
    status_.engaged = engaged;
    status_.changed_ns = now_ns;
    ++status_.transitions;
  }
  return status_;
}

}  // namespace openmaster::leader
