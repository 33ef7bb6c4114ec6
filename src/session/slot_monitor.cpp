#include "session/slot_monitor.hpp"

#include <algorithm>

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
  if (late_ns > static_cast<double>(period_ns_)) {
    ++f_.missed;  // the wall clock is more than one period ahead: this cycle is late
    if (!was_late_) ++f_.overruns;
    was_late_ = true;
  } else {
    was_late_ = false;
  }
}

}  // namespace openmaster::session
