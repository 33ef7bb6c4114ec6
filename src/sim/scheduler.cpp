#include "sim/scheduler.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "core/units.hpp"

namespace openmaster::sim {

double Rng::normal() {
  double u1 = uniform();
  while (u1 <= 0.0) u1 = uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(core::kTwoPi * u2);
}

LockstepScheduler::LockstepScheduler(core::SimClock& clock, const SchedulerConfig& config)
    : clock_(clock), config_(config), physics_period_ns_(0) {
  if (!(config.physics_rate_hz >= 100.0 && config.physics_rate_hz <= 10000.0)) {
    throw std::invalid_argument("scheduler: physics_rate_hz must be in [100, 10000] Hz, got " +
                                std::to_string(config.physics_rate_hz));
  }
  if (!(config.real_time_factor > 0.0)) {
    throw std::invalid_argument("scheduler: real_time_factor must be > 0, got " +
                                std::to_string(config.real_time_factor));
  }
  physics_period_ns_ = static_cast<int64_t>(std::llround(1e9 / config.physics_rate_hz));
}

void LockstepScheduler::set_physics(Tick physics) { physics_ = std::move(physics); }

int LockstepScheduler::add_node(std::string name, int64_t period_ns, Tick tick, int64_t phase_ns) {
  if (period_ns < 0) {
    throw std::invalid_argument("scheduler: node '" + name + "' has negative period " +
                                std::to_string(period_ns) + " ns");
  }
  if (!tick) throw std::invalid_argument("scheduler: node '" + name + "' has no callback");
  Node n;
  n.name = std::move(name);
  n.period_ns = period_ns;
  n.phase_ns = clock_.now_ns() + phase_ns;
  n.tick = std::move(tick);
  nodes_.push_back(std::move(n));
  return static_cast<int>(nodes_.size()) - 1;
}

void LockstepScheduler::step() {
  const int64_t t = clock_.now_ns();
  for (Node& n : nodes_) {
    if (n.period_ns == 0) {
      n.tick(t);
      ++n.runs;
      continue;
    }
    if (n.phase_ns + n.k * n.period_ns > t) continue;
    n.tick(t);
    ++n.runs;
    // Next deadline strictly after t (skips slots only if a node's period is below dt).
    while (n.phase_ns + n.k * n.period_ns <= t) ++n.k;
  }
  if (physics_) physics_(t);
  clock_.set_ns(t + physics_period_ns_);
  ++ticks_;
  if (config_.pacing == Pacing::kWallClock) pace();
}

void LockstepScheduler::pace() {
  if (wall_start_ns_ < 0) {
    wall_start_ns_ = wall_.now_ns();
    sim_start_ns_ = clock_.now_ns() - physics_period_ns_;
  }
  const double sim_elapsed = static_cast<double>(clock_.now_ns() - sim_start_ns_);
  const auto wall_due =
      wall_start_ns_ + static_cast<int64_t>(sim_elapsed / config_.real_time_factor);
  wall_.sleep_until_ns(wall_due);
}

void LockstepScheduler::run_for(int64_t duration_ns) {
  const int64_t end = clock_.now_ns() + duration_ns;
  while (clock_.now_ns() < end) step();
}

bool LockstepScheduler::run_until(const std::function<bool()>& predicate, int64_t duration_ns) {
  const int64_t end = clock_.now_ns() + duration_ns;
  while (clock_.now_ns() < end) {
    step();
    if (predicate()) return true;
  }
  return false;
}

}  // namespace openmaster::sim
