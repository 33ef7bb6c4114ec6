#include "session/operator_timeline.hpp"

#include <stdexcept>

#include "core/units.hpp"

namespace openmaster::session {

const char* scenario_name(Scenario s) {
  switch (s) {
    case Scenario::kBench:
      return "bench";
    case Scenario::kClutch:
      return "clutch";
    case Scenario::kProcedure:
      return "procedure";
    case Scenario::kHandsOn:
      return "hands-on";
    case Scenario::kPractice:
      return "practice";
  }
  return "?";
}

bool parse_scenario(const std::string& name, Scenario& out) {
  for (const Scenario s : {Scenario::kBench, Scenario::kClutch, Scenario::kProcedure,
                           Scenario::kHandsOn, Scenario::kPractice}) {
    if (name == scenario_name(s)) {
      out = s;
      return true;
    }
  }
  return false;
}

std::vector<OperatorSegment> plan_operator_segments(Scenario scenario, double duration_s,
                                                    uint64_t seed, const sim::OperatorConfig& base,
                                                    double bench_segment_s) {
  std::vector<OperatorSegment> plan;
  auto make = [&](const char* label, sim::OperatorScript script, double length_s) {
    OperatorSegment p;
    p.label = label;
    p.config = base;
    p.config.seed = seed != 0 ? seed * 1000 + plan.size() : base.seed;
    p.config.script = script;
    p.config.duration_s = length_s;
    if (!plan.empty()) p.config.pedal_press_at_s = 0.0;  // stays engaged across the boundary
    plan.push_back(p);
  };
  switch (scenario) {
    case Scenario::kBench: {
      const double seg = duration_s > 0 ? duration_s / 4.0 : bench_segment_s;
      make("line", sim::OperatorScript::kLine, seg);
      make("circle", sim::OperatorScript::kCircle, seg);
      make("free", sim::OperatorScript::kFree, seg);
      make("clutch", sim::OperatorScript::kClutchTrials, seg);
      break;
    }
    case Scenario::kClutch:
      make("clutch", sim::OperatorScript::kClutchTrials, duration_s > 0 ? duration_s : 40.0);
      break;
    case Scenario::kProcedure:
      make("procedure", base.script, duration_s > 0 ? duration_s : 600.0);
      break;
    case Scenario::kHandsOn:
      make("hands-on", sim::OperatorScript::kHold, duration_s > 0 ? duration_s : 3600.0);
      plan.back().config.pedal_press_at_s = 1e9;  // pedals up: the page presses them
      plan.back().config.hold_twist_interval_s = 0.0;
      plan.back().config.bench_grip_period_s = 0.0;
      break;
    case Scenario::kPractice:
      // The hands rest where they are; the practice operator (or the page) moves them, presses
      // the pedals and the levers through the hands-on input.
      make("practice", sim::OperatorScript::kHold, duration_s > 0 ? duration_s : 60.0);
      plan.back().config.pedal_press_at_s = 1e9;
      plan.back().config.hold_twist_interval_s = 0.0;
      plan.back().config.bench_grip_period_s = 0.0;
      break;
  }
  return plan;
}

OperatorTimeline::OperatorTimeline(sim::LeaderWorld& world, std::vector<OperatorSegment> plan)
    : plan_(std::move(plan)) {
  if (plan_.empty()) throw std::invalid_argument("operator timeline: empty plan");
  for (const auto& p : plan_) {
    ops_.push_back(std::make_unique<sim::OperatorModel>(world, p.config));
    start_ns_.push_back(total_ns_);
    total_ns_ += core::s_to_ns(p.config.duration_s);
  }
}

void OperatorTimeline::attach(sim::LockstepScheduler& scheduler) {
  scheduler.add_node("operator", 0, [this](int64_t now) { update(now); });
}

void OperatorTimeline::start(int64_t now_ns) {
  t0_ns_ = now_ns;
  current_ = 0;
  ops_[0]->start(now_ns);
}

void OperatorTimeline::update(int64_t now_ns) noexcept {
  while (current_ + 1 < ops_.size() && now_ns - t0_ns_ >= start_ns_[current_ + 1]) {
    ++current_;
    ops_[current_]->start(now_ns);
  }
  ops_[current_]->update(now_ns);
}

}  // namespace openmaster::session
