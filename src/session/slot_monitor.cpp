#include "session/slot_monitor.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::session {

void SlotMonitor::cycle(int64_t now_ns) noexcept {
  ++f_.cycles;
  if (last_ns_ >= 0 && now_ns - last_ns_ != period_ns_) ++f_.missed;
  last_ns_ = now_ns;
  if (wall_ == nullptr) return;
  const int64_t wall_now = wall_->now_ns();
  if (wall0_ns_ < 0) {
    if (now_ns == start_ns_) return;
    wall0_ns_ = wall_now;
    sim0_ns_ = now_ns;
  }
  const auto sim_elapsed = static_cast<double>(now_ns - sim0_ns_) / rtf_;
  const double late_ns = static_cast<double>(wall_now - wall0_ns_) - sim_elapsed;
  f_.max_late_ns = std::max(f_.max_late_ns, static_cast<int64_t>(late_ns));
  if (now_ns != sim0_ns_) lag_->add(static_cast<int64_t>(late_ns));
  if (late_ns > static_cast<double>(period_ns_)) {
    ++f_.missed;  // the wall clock is more than one period ahead: this cycle is late
    if (!was_late_) ++f_.overruns;
    was_late_ = true;
  } else {
    was_late_ = false;
  }
}

void LagHistogram::add(int64_t lag_ns) noexcept {
  min_ = n_ == 0 ? lag_ns : std::min(min_, lag_ns);
  max_ = n_ == 0 ? lag_ns : std::max(max_, lag_ns);
  ++n_;
  const auto last = static_cast<int64_t>(bins_.size()) - 1;
  int64_t bin = 0;
  if (lag_ns < -kBelowNs || lag_ns >= kAboveNs) {
    ++out_;
    bin = lag_ns < 0 ? 0 : last;
  } else {
    bin = (lag_ns + kBelowNs) / kBinNs;
  }
  ++bins_[static_cast<std::size_t>(bin)];
}

int64_t LagHistogram::percentile(double p) const noexcept {
  const auto rank =
      std::max<int64_t>(1, static_cast<int64_t>(std::ceil(p * static_cast<double>(n_))));
  int64_t seen = 0;
  for (std::size_t b = 0; b < bins_.size(); ++b) {
    seen += bins_[b];
    if (seen >= rank) {
      // The bin's lower edge, within the exact range of the samples.
      const int64_t v = static_cast<int64_t>(b) * kBinNs - kBelowNs;
      return std::clamp(v, min_, max_);
    }
  }
  return max_;
}

LatenessFigures LagHistogram::figures() const noexcept {
  if (n_ == 0) return {};
  return {.samples = n_,
          .p50_ns = percentile(0.50) - min_,
          .p99_ns = percentile(0.99) - min_,
          .max_ns = max_ - min_,
          .out_of_range = out_};
}

}  // namespace openmaster::session
