// The sides as objects: ConsoleSide's safe stop (every activated hand deactivated exactly once,
// whatever path leaves scope), FollowerSide's 1 kHz step (allocates nothing, adapter events
// included, and they reach the printer), the slot monitor and the operator timeline.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "core/clock.hpp"
#include "link/codec.hpp"
#include "session/console_side.hpp"
#include "session/follower_side.hpp"
#include "session/operator_timeline.hpp"
#include "session/slot_monitor.hpp"
#include "sim/sim_devices.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::session {
namespace {

// A real pedal, counted: how often the hand activated and deactivated it; optionally refusing
// activation (as an unplugged device does).
class CountingPedal final : public devices::ClutchPedal {
 public:
  explicit CountingPedal(devices::ClutchPedal& inner, bool refuse = false)
      : inner_(inner), refuse_(refuse) {}
  const char* name() const noexcept override { return inner_.name(); }
  void configure() override { inner_.configure(); }
  void activate() override {
    ++activations;
    if (refuse_) throw std::runtime_error("pedal unplugged");
    inner_.activate();
  }
  void deactivate() noexcept override {
    ++deactivations;
    inner_.deactivate();
  }
  [[nodiscard]] devices::DeviceState state() const noexcept override { return inner_.state(); }
  [[nodiscard]] devices::Fault fault() const noexcept override { return inner_.fault(); }
  bool clear_fault() noexcept override { return inner_.clear_fault(); }
  [[nodiscard]] bool pressed() const noexcept override { return inner_.pressed(); }
  [[nodiscard]] bool poll(devices::PedalEvent& out) noexcept override { return inner_.poll(out); }
  int activations = 0, deactivations = 0;

 private:
  devices::ClutchPedal& inner_;
  bool refuse_;
};

struct Rig {
  core::SimClock clock;
  sim::SimConsole console{sim::SimConsoleConfig{}, clock, OPENMASTER_SOURCE_DIR};
  std::array<leader::LeaderConfig, 2> configs = leader_configs_for_rig(
      {leader::default_leader_config(leader::Side::kRight),
       leader::default_leader_config(leader::Side::kLeft)},
      console.world(), ArmCalibration::kOracle, sim::SimGraspConfig{}, 19.53);
};

TEST(ConsoleSide, EveryActivatedHandIsDeactivatedOnceWhateverLeavesScope) {
  // Normal end, explicit stop, then the destructor: once.
  {
    Rig rig;
    const sim::ConsoleDevices dev = rig.console.devices();
    CountingPedal r(*dev.pedal[0]), l(*dev.pedal[1]);
    {
      ConsoleSide side(rig.configs, OPENMASTER_SOURCE_DIR, console_hand_devices(dev, {&r, &l}));
      side.activate();
      EXPECT_TRUE(side.active());
      for (int k = 0; k < 10; ++k) side.cycle(k * kConsolePeriodNs);
      side.stop();
      side.stop();
      EXPECT_EQ(side.deactivations(0), 1);
      EXPECT_EQ(side.deactivations(1), 1);
      EXPECT_NE(side.stop_report().find("right deactivated 1x"), std::string::npos)
          << side.stop_report();
      EXPECT_EQ(side.stop_report().find(" active"), std::string::npos) << side.stop_report();
    }
    EXPECT_EQ(r.deactivations, 1);
    EXPECT_EQ(l.deactivations, 1);
    EXPECT_EQ(dev.arm[0]->state(), devices::DeviceState::kInactive);
    EXPECT_EQ(dev.wrist[1][1]->state(), devices::DeviceState::kInactive);
  }
  // An exception after activation: the destructor stops both hands while unwinding.
  {
    Rig rig;
    const sim::ConsoleDevices dev = rig.console.devices();
    CountingPedal r(*dev.pedal[0]), l(*dev.pedal[1]);
    try {
      ConsoleSide side(rig.configs, OPENMASTER_SOURCE_DIR, console_hand_devices(dev, {&r, &l}));
      side.activate();
      throw std::runtime_error("DDS participant refused");
    } catch (const std::runtime_error&) {
    }
    EXPECT_EQ(r.deactivations, 1);
    EXPECT_EQ(l.deactivations, 1);
    EXPECT_EQ(dev.arm[1]->state(), devices::DeviceState::kInactive);
  }
  // Never activated: nothing to stop.
  {
    Rig rig;
    const sim::ConsoleDevices dev = rig.console.devices();
    CountingPedal r(*dev.pedal[0]), l(*dev.pedal[1]);
    { ConsoleSide side(rig.configs, OPENMASTER_SOURCE_DIR, console_hand_devices(dev, {&r, &l})); }
    EXPECT_EQ(r.deactivations, 0);
    EXPECT_EQ(l.deactivations, 0);
  }
}

TEST(ConsoleSide, ActivationIsAllOrNothing) {
  Rig rig;
  const sim::ConsoleDevices dev = rig.console.devices();
  CountingPedal r(*dev.pedal[0]), l(*dev.pedal[1], /*refuse=*/true);
  ConsoleSide side(rig.configs, OPENMASTER_SOURCE_DIR, console_hand_devices(dev, {&r, &l}));
  try {
    side.activate();
    FAIL() << "activation must report the refusing device";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("pedal unplugged"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(side.active());
  EXPECT_EQ(r.deactivations, 1) << "the right hand, fully active, is stopped";
  EXPECT_EQ(l.deactivations, 1) << "the left hand's arm and wrist were active: stopped too";
  EXPECT_EQ(dev.arm[0]->state(), devices::DeviceState::kInactive);
  EXPECT_EQ(dev.arm[1]->state(), devices::DeviceState::kInactive);
  side.stop();
  EXPECT_EQ(r.deactivations, 1);
  EXPECT_EQ(l.deactivations, 1);
}

// Samples of a hand that engages: valid, clutch pressed; then the stream stops (stale hold).
link::MasterState sample(int side, uint32_t seq, int64_t t_ns) {
  link::MasterState ms;
  ms.stamp_ns = t_ns;
  ms.seq = seq;
  ms.side = side == 0 ? link::Side::kRight : link::Side::kLeft;
  ms.clutch = seq >= 5 ? 1 : 0;  // released first (the adapter wants a release), then engaged
  ms.flags = link::master_flags::kAll;
  ms.position_W_m = {0.01 * std::sin(0.05 * seq), 0.0, 0.2};
  return ms;
}

TEST(FollowerSide, StepAllocatesNothingIncludingAdapterEventsAndTheyArePrinted) {
  FollowerSide side(sim::FollowerWorldConfig{}, follower::FollowerConfig{},
                    {.record_rate_hz = 500.0, .state_rate_hz = 200.0, .events = true});
  ASSERT_TRUE(side.start(0));
  std::array<uint8_t, link::kMasterStateWireSize> wire{};
  int64_t now = 0;
  uint32_t seq = 0;
  auto tick = [&](bool send) {
    now += kFollowerPeriodNs;
    if (send && now % 5'000'000 == 0) {
      for (int h = 0; h < 2; ++h) {
        link::encode(sample(h, seq, now), wire);
        if (seq % 2 == 0) {
          side.on_master_state(h, wire, now, now);
        } else {
          side.offer(h, sample(h, seq, now), now, now);  // the transport's ring path
        }
      }
      ++seq;
    }
    side.step(now, now + 100'000);
    OutgoingState out;
    while (side.poll_state(out)) {
    }
  };
  for (int k = 0; k < 100; ++k) tick(true);  // warm up: engaged
  ASSERT_EQ(side.arm(0).adapter().state(), link::AdapterState::kEngaged);
  AdapterEventLine drained;
  while (side.events().try_pop(drained)) {
  }
  {
    openmaster::test::AllocGuard guard;
    for (int k = 0; k < 200; ++k) tick(true);
    for (int k = 0; k < 60; ++k) tick(false);  // the stream stops: a stale hold per hand
    std::array<uint8_t, 10> bad{};             // and a malformed sample
    side.on_master_state(0, bad, now, now);
    side.step(now + kFollowerPeriodNs);
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_EQ(side.arm(0).adapter().state(), link::AdapterState::kFault);
  EXPECT_EQ(side.arm(0).adapter().reason(), link::HoldReason::kStale);
  EXPECT_GE(side.figures(0).malformed, 1U);
  EXPECT_EQ(side.events_dropped(), 0U);
  // The events reach the terminal through the printer thread.
  char path[] = "/tmp/om_events_XXXXXX";
  const int fd = ::mkstemp(path);
  ASSERT_GE(fd, 0);
  std::FILE* out = ::fdopen(fd, "w+");
  {
    EventPrinter printer(side.events(), out);
    printer.stop();
    EXPECT_GE(printer.printed(), 2U);
  }
  std::rewind(out);
  std::string text(4096, '\0');
  text.resize(std::fread(text.data(), 1, text.size(), out));
  std::fclose(out);
  ::unlink(path);
  EXPECT_NE(text.find("event t_s="), std::string::npos) << text;
  EXPECT_NE(text.find("hand=right state=fault reason=stale"), std::string::npos) << text;
  EXPECT_NE(text.find("hand=left state=fault reason=stale"), std::string::npos) << text;
  EXPECT_NE(text.find("since_valid_ms=19.00"), std::string::npos)
      << "the hold comes at the first tick past the 18 ms window: " << text;
}

TEST(FollowerSide, StopDisablesBothAdaptersOnce) {
  FollowerSide side(sim::FollowerWorldConfig{}, follower::FollowerConfig{}, {});
  ASSERT_TRUE(side.start(0));
  EXPECT_EQ(side.arm(1).adapter().state(), link::AdapterState::kReleased);
  side.stop();
  EXPECT_EQ(side.arm(0).adapter().state(), link::AdapterState::kDisabled);
  EXPECT_EQ(side.arm(1).adapter().state(), link::AdapterState::kDisabled);
}

// A clock the test sets.
class ManualClock final : public core::Clock {
 public:
  [[nodiscard]] int64_t now_ns() const override { return t; }
  void sleep_until_ns(int64_t d) override { t = d; }
  int64_t t = 0;
};

TEST(SlotMonitor, CountsOffSlotCyclesAndPacedLatenessEpisodes) {
  SlotMonitor unpaced(1'000'000, nullptr, 1.0, 0);
  for (int64_t t : {0, 1'000'000, 2'000'000, 4'000'000, 5'000'000}) unpaced.cycle(t);
  EXPECT_EQ(unpaced.figures().missed, 1) << "the skipped slot at 3 ms";
  EXPECT_EQ(unpaced.figures().cycles, 5);

  ManualClock wall;
  wall.t = 1'000'000'000;
  SlotMonitor paced(1'000'000, &wall, 2.0, 0);  // twice real time: 1 ms of session = 0.5 ms
  paced.cycle(0);                               // the first tick: not measured
  paced.cycle(1'000'000);                       // reference
  wall.t += 500'000;
  paced.cycle(2'000'000);  // on time
  wall.t += 2'000'000;     // the wall runs 1.5 ms ahead of the paced schedule: late
  paced.cycle(3'000'000);
  wall.t += 500'000;
  paced.cycle(4'000'000);  // still late: same episode
  wall.t -= 1'500'000;     // (the clock is the test's) back on schedule
  paced.cycle(5'000'000);
  wall.t += 3'000'000;
  paced.cycle(6'000'000);  // a second episode
  EXPECT_EQ(paced.figures().missed, 3);
  EXPECT_EQ(paced.figures().overruns, 2);
  EXPECT_EQ(paced.figures().max_late_ns, 2'000'000);
}

// The lateness distribution is taken against the run's earliest wake: a reference cycle that
// woke 300 µs late does not shift it. 100 cycles: 88 woke 10 µs after the best one, 10 woke
// 210 µs after it, one 2.51 ms after it; nothing is allocated per cycle.
TEST(SlotMonitor, LatenessPercentilesAreAboveTheEarliestWakeAndAllocateNothing) {
  ManualClock wall;
  wall.t = 1'000'000'000;
  SlotMonitor m(5'000'000, &wall, 1.0, 0);
  m.cycle(0);  // the first tick
  const int64_t wall0 = wall.t + 300'000;
  wall.t = wall0;
  m.cycle(5'000'000);  // the reference, 300 µs late
  {
    openmaster::test::AllocGuard guard;
    for (int k = 0; k < 100; ++k) {
      const int64_t t = 10'000'000 + 5'000'000 * int64_t{k};
      int64_t late = 10'000;  // −300 µs + 10 µs above the best, relative to the reference
      if (k == 50) late = 0;  // the best wake of the run
      if (k >= 60 && k < 70) late = 210'000;
      if (k == 80) late = 2'510'000;
      wall.t = wall0 + (t - 5'000'000) - 300'000 + late;
      m.cycle(t);
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  const LatenessFigures w = m.lateness();
  EXPECT_EQ(w.samples, 100);
  EXPECT_EQ(w.p50_ns, 10'000);
  EXPECT_EQ(w.p99_ns, 210'000);
  EXPECT_EQ(w.max_ns, 2'510'000);
  EXPECT_EQ(w.out_of_range, 0);
  EXPECT_EQ(SlotMonitor(5'000'000, nullptr, 1.0, 0).lateness().samples, 0) << "not paced";
}

TEST(OperatorTimeline, BenchPlanSwitchesSegmentsAtTheirBoundaries) {
  sim::OperatorConfig base;
  const auto plan = plan_operator_segments(Scenario::kBench, 8.0, 3, base, 40.0);
  ASSERT_EQ(plan.size(), 4U);
  EXPECT_EQ(plan[0].label, "line");
  EXPECT_EQ(plan[3].label, "clutch");
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(plan[k].config.seed, 3000 + k);
    EXPECT_DOUBLE_EQ(plan[k].config.duration_s, 2.0);
  }
  EXPECT_DOUBLE_EQ(plan[1].config.pedal_press_at_s, 0.0) << "engaged across the boundary";
  EXPECT_EQ(plan_operator_segments(Scenario::kBench, 0.0, 3, base, 40.0)[0].config.duration_s,
            40.0);
  EXPECT_EQ(plan_operator_segments(Scenario::kProcedure, 5.0, 0, base, 40.0)[0].config.seed,
            base.seed)
      << "seed 0 keeps the configured seed";
  const auto hands_on = plan_operator_segments(Scenario::kHandsOn, 0.0, 1, base, 40.0);
  EXPECT_GT(hands_on[0].config.pedal_press_at_s, 1e8) << "pedals up: the page presses them";

  core::SimClock clock;
  sim::SimConsole console(sim::SimConsoleConfig{}, clock, OPENMASTER_SOURCE_DIR);
  OperatorTimeline timeline(console.world(), plan);
  EXPECT_EQ(timeline.total_ns(), 8'000'000'000);
  const int64_t t0 = 7'000'000;
  timeline.start(t0);
  timeline.update(t0 + 1'999'000'000);
  EXPECT_EQ(timeline.label(), "line");
  timeline.update(t0 + 2'000'000'000);
  EXPECT_EQ(timeline.label(), "circle");
  timeline.update(t0 + 7'500'000'000);  // two boundaries at once
  EXPECT_EQ(timeline.label(), "clutch");
  EXPECT_EQ(timeline.index(), 3U);
  Scenario s;
  EXPECT_TRUE(parse_scenario("hands-on", s));
  EXPECT_EQ(s, Scenario::kHandsOn);
  EXPECT_FALSE(parse_scenario("surgery", s));
}

}  // namespace
}  // namespace openmaster::session
