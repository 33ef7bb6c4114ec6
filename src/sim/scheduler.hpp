#pragma once
// Lockstep scheduler of a simulated session (DESIGN.md §4): one physics step at a fixed period
// (1–2 kHz) and any number of nodes at their own periods, all on one core::SimClock.
//
// Order inside one physics tick at time t (the clock reads t throughout):
//   1. every node whose next deadline is ≤ t runs, in registration order, with now_ns = t;
//      its next deadline is then k·period + phase for the smallest k with deadline > t
//      (a node whose period is not a multiple of the physics period, e.g. 167 Hz, fires at the
//      first tick at or after each of its deadlines, so its mean rate is exact);
//      a node with period 0 runs at every tick ("as events come", e.g. pedal edges);
//   2. the physics callback advances the world from t to t + dt;
//   3. the clock is set to t + dt.
// Nothing here depends on what the nodes are (leader controllers, grasp sampler, follower at
// 1 kHz, recorders): the sim part does not know the leader part. Deterministic: the same
// registrations and inputs give the same call sequence. step() allocates nothing.
//
// Pacing: kHeadless runs as fast as the CPU allows; kWallClock sleeps so that simulated time
// advances at `real_time_factor` × wall-clock time (1 = real time).

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/clock.hpp"

namespace openmaster::sim {

// Deterministic random stream (SplitMix64). Used for every seeded choice in the simulation so
// that results do not depend on the standard library's distribution implementations.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next_u64() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal (Box–Muller).
  double normal();
  // A child stream for a sub-component (independent of how much the parent is used later).
  Rng split(uint64_t salt) const { return Rng(state_ ^ (0xD1B54A32D192ED03ULL * (salt + 1))); }

 private:
  uint64_t state_;
};

enum class Pacing { kHeadless, kWallClock };

struct SchedulerConfig {
  double physics_rate_hz = 1000.0;  // Hz, 1000–2000
  Pacing pacing = Pacing::kHeadless;
  double real_time_factor = 1.0;  // simulated s per wall s when paced (kWallClock)
  template <class V>
  void visit(V& v) {
    v("physics_rate_hz", physics_rate_hz);
    v.choice("pacing", pacing,
             {{"headless", Pacing::kHeadless}, {"wall_clock", Pacing::kWallClock}});
    v("real_time_factor", real_time_factor);
  }
};

class LockstepScheduler {
 public:
  using Tick = std::function<void(int64_t now_ns)>;

  // Throws std::invalid_argument for a physics rate outside [100, 10000] Hz or a bad factor.
  LockstepScheduler(core::SimClock& clock, const SchedulerConfig& config);

  // The world step t → t + dt (exactly one). Setup only.
  void set_physics(Tick physics);
  // Registers a node. period_ns = 0: every physics tick. phase_ns: offset of its first deadline
  // from the clock's time at registration. Returns the node index. Setup only.
  int add_node(std::string name, int64_t period_ns, Tick tick, int64_t phase_ns = 0);

  // One physics tick (nodes due, physics, clock). Allocation-free.
  void step();
  // Runs ticks until the clock has advanced by at least duration_ns.
  void run_for(int64_t duration_ns);
  // Runs until predicate() is true (checked after every tick) or duration_ns elapsed.
  // Returns true if the predicate ended the run.
  bool run_until(const std::function<bool()>& predicate, int64_t duration_ns);

  [[nodiscard]] int64_t physics_period_ns() const { return physics_period_ns_; }
  [[nodiscard]] int64_t now_ns() const { return clock_.now_ns(); }
  [[nodiscard]] int64_t ticks() const { return ticks_; }
  [[nodiscard]] int node_count() const { return static_cast<int>(nodes_.size()); }
  [[nodiscard]] const std::string& node_name(int i) const {
    return nodes_[static_cast<std::size_t>(i)].name;
  }
  // Times node i has run.
  [[nodiscard]] int64_t node_runs(int i) const { return nodes_[static_cast<std::size_t>(i)].runs; }
  core::SimClock& clock() { return clock_; }

 private:
  struct Node {
    std::string name;
    int64_t period_ns = 0;
    int64_t phase_ns = 0;  // absolute time of deadline 0
    int64_t k = 0;         // index of the next deadline
    int64_t runs = 0;
    Tick tick;
  };
  void pace();

  core::SimClock& clock_;
  SchedulerConfig config_;
  int64_t physics_period_ns_;
  Tick physics_;
  std::vector<Node> nodes_;
  int64_t ticks_ = 0;
  core::SteadyClock wall_;
  int64_t wall_start_ns_ = -1;
  int64_t sim_start_ns_ = 0;
};

}  // namespace openmaster::sim
