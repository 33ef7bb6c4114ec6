#pragma once
// The simulated operator's timeline: a plan of scripted segments (sim::OperatorModel each) played
// one after the other on the simulated console, switching at the segment boundaries. `sim` and
// `console` (with simulated or emulated devices) share it, so both move the hands the same way
// for the same seed.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sim/leader_world.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"

namespace openmaster::session {

// kHandsOn: the simulated operator holds both handles still with the pedals up; the live page
// (--ui) drives them: drag, wrist twist, grasp and pedal (engage/release). kPractice: the same
// still hands, moved by the practice operator (session/practice_operator.hpp) in the practice
// scene, or by the page with --ui.
enum class Scenario { kBench, kClutch, kProcedure, kHandsOn, kPractice };

// "bench", "clutch", "procedure", "hands-on", "practice".
const char* scenario_name(Scenario s);
// The inverse; false on an unknown name.
bool parse_scenario(const std::string& name, Scenario& out);

// One segment of the plan: its label (the recording's segment name) and the operator model's
// configuration (script, seed, length).
struct OperatorSegment {
  std::string label;
  sim::OperatorConfig config;
};

// The plan for a scenario: segment k gets seed·1000 + k (seed 0: the base's own seed for every
// segment), every segment after the first starts with the pedal already pressed (it stays
// engaged across the boundary). bench = line, circle, free, clutch trials, each duration_s / 4
// (bench_segment_s when duration_s <= 0); clutch = clutch trials (40 s); procedure = the base's
// script (the sessions' configs default it to the procedure script; 600 s); hands-on = the operator
// holds the handles still, pedals up (3600 s); practice = the same, 60 s. `base` is the rest of the
// operator's configuration.
std::vector<OperatorSegment> plan_operator_segments(Scenario scenario, double duration_s,
                                                    uint64_t seed, const sim::OperatorConfig& base,
                                                    double bench_segment_s);

class OperatorTimeline {
 public:
  OperatorTimeline(sim::LeaderWorld& world, std::vector<OperatorSegment> plan);
  // Registers the operator node (every physics tick, before the rig's nodes: it sets the tick's
  // inputs). Call start() once before the scheduler runs.
  void attach(sim::LockstepScheduler& scheduler);
  void start(int64_t now_ns);
  // The node body: switches segment at the boundaries, updates the current model.
  void update(int64_t now_ns) noexcept;

  [[nodiscard]] sim::OperatorModel& current() noexcept { return *ops_[current_]; }
  [[nodiscard]] const sim::OperatorModel& current() const noexcept { return *ops_[current_]; }
  [[nodiscard]] const std::string& label() const noexcept { return plan_[current_].label; }
  [[nodiscard]] std::size_t index() const noexcept { return current_; }
  [[nodiscard]] const std::vector<OperatorSegment>& plan() const noexcept { return plan_; }
  // Sum of the segments' lengths, ns.
  [[nodiscard]] int64_t total_ns() const noexcept { return total_ns_; }

 private:
  std::vector<OperatorSegment> plan_;
  std::vector<std::unique_ptr<sim::OperatorModel>> ops_;
  std::vector<int64_t> start_ns_;  // segment starts, relative to start()
  int64_t total_ns_ = 0;
  int64_t t0_ns_ = 0;
  std::size_t current_ = 0;
};

}  // namespace openmaster::session
