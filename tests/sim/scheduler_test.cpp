// Lockstep scheduler: node rates and order on simulated time, pacing, determinism of whole runs.
#include "sim/scheduler.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <utility>
#include <vector>

#include "core/units.hpp"
#include "leader_test_harness.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::sim {
namespace {

TEST(Scheduler, NodesRunAtTheirRatesInRegistrationOrder) {
  core::SimClock clock;
  LockstepScheduler s(clock, SchedulerConfig{});
  std::vector<std::pair<int, int64_t>> calls;
  calls.reserve(10000);
  int physics = 0;
  s.set_physics([&](int64_t t) {
    EXPECT_EQ(t, clock.now_ns());
    ++physics;
  });
  s.add_node("ctrl", 5'000'000, [&](int64_t t) { calls.emplace_back(0, t); });
  s.add_node("grasp", static_cast<int64_t>(1e9 / 167.0),
             [&](int64_t t) { calls.emplace_back(1, t); });
  s.add_node("every", 0, [&](int64_t) {});
  s.add_node(
      "follower", 1'000'000, [&](int64_t t) { calls.emplace_back(2, t); }, 500'000);
  s.run_for(core::kNsPerS);
  EXPECT_EQ(physics, 1000);
  EXPECT_EQ(clock.now_ns(), core::kNsPerS);
  EXPECT_EQ(s.node_runs(0), 200);
  EXPECT_EQ(s.node_runs(1), 167);
  EXPECT_EQ(s.node_runs(2), 1000);
  EXPECT_EQ(s.node_runs(3), 999);  // phase 0.5 ms: first at the 1 ms tick
  int64_t last_ctrl = -5'000'000;
  for (std::size_t i = 0; i < calls.size(); ++i) {
    if (calls[i].first == 0) {
      EXPECT_EQ(calls[i].second - last_ctrl, 5'000'000);
      last_ctrl = calls[i].second;
    }
    if (i > 0 && calls[i].second == calls[i - 1].second) {
      EXPECT_LT(calls[i - 1].first, calls[i].first);  // same tick: registration order
    }
  }
  EXPECT_THROW(LockstepScheduler(clock, SchedulerConfig{50.0}), std::invalid_argument);
  EXPECT_THROW(s.add_node("neg", -1, [](int64_t) {}), std::invalid_argument);
}

TEST(Scheduler, StepAllocatesNothing) {
  core::SimClock clock;
  LockstepScheduler s(clock, SchedulerConfig{});
  int64_t sum = 0;
  s.set_physics([&](int64_t t) { sum += t; });
  s.add_node("a", 5'000'000, [&](int64_t t) { sum -= t; });
  openmaster::test::AllocGuard guard;
  for (int k = 0; k < 100; ++k) s.step();
  EXPECT_EQ(guard.allocations(), 0);
}

TEST(Scheduler, WallClockPacingFollowsTheFactor) {
  // The scheduler's own lateness, measured at every tick by a node (period 0): tick k runs at
  // wall time w_k for simulated time t_k; at factor f it is due at w_0 + (t_k − t_0)/f.
  //  - lower bound (every tick): never early. The scheduler sleeps to absolute deadlines, so
  //    w_k ≥ due_k exactly (1 ns for the integer truncation of the deadline).
  //  - upper bound: lateness does not accumulate (absolute deadlines: a tick delayed by a
  //    preemption is followed by ticks without sleep until the schedule is met again), so after
  //    any stall the ticks are on time again. The smallest lateness over the second half of the
  //    run is at most 5 ms (10 % of the 50-ms paced run): that needs one wakeup within 5 ms of
  //    its deadline among the 50 ticks of the second half (25 ms of wall), which a loaded 2-core
  //    machine gives; pacing at the wrong factor does not (at 1× every tick of the second half is ≥
  //    25 ms late, at 1.5× ≥ 8 ms). Measured over 20 runs beside two busy loops on the 2-core
  //    machine: smallest second-half lateness 0.02–0.08 ms (bound 5 ms); the largest single-tick
  //    lateness reached 12.4 ms, which is why the bound is not on the worst tick or on the total
  //    wall time.
  core::SimClock clock;
  SchedulerConfig c;
  c.pacing = Pacing::kWallClock;
  c.real_time_factor = 2.0;
  LockstepScheduler s(clock, c);
  const core::SteadyClock wall;
  std::vector<std::pair<int64_t, int64_t>> ticks;  // (t_k simulated, w_k wall), ns
  ticks.reserve(200);
  s.add_node("probe", 0, [&](int64_t t) { ticks.emplace_back(t, wall.now_ns()); });
  const int64_t wall_start_ns = wall.now_ns();
  s.run_for(core::s_to_ns(0.1));  // 0.1 s simulated at 2× → 50 ms wall
  const int64_t wall_ns = wall.now_ns() - wall_start_ns;
  ASSERT_EQ(ticks.size(), 100U);
  const auto [t0, w0] = ticks.front();
  int64_t min_late_second_half_ns = INT64_MAX, max_late_ns = 0;
  for (std::size_t k = 1; k < ticks.size(); ++k) {
    const auto [t, w] = ticks[k];
    const auto due = w0 + static_cast<int64_t>(static_cast<double>(t - t0) / c.real_time_factor);
    const int64_t late_ns = w - due;
    EXPECT_GE(late_ns, -1) << "tick " << k << " ran early";
    max_late_ns = std::max(max_late_ns, late_ns);
    if (k >= ticks.size() / 2) min_late_second_half_ns = std::min(min_late_second_half_ns, late_ns);
  }
  EXPECT_GE(wall_ns, 50'000'000 - 1);  // 100 paced steps of 0.5 ms, to absolute deadlines
  EXPECT_LE(min_late_second_half_ns, 5'000'000);
  std::printf("paced 0.1 s at 2x: wall %.2f ms, lateness min (2nd half) %.3f ms, max %.3f ms\n",
              static_cast<double>(wall_ns) * 1e-6,
              static_cast<double>(min_late_second_half_ns) * 1e-6,
              static_cast<double>(max_late_ns) * 1e-6);
}

std::vector<double> trajectory(uint64_t operator_seed, uint64_t truth_seed) {
  test::ControlledRig::Options o;
  o.op.script = OperatorScript::kProcedure;
  o.op.duration_s = 30.0;
  o.op.clutch_rate_per_min = 20.0;
  o.op.seed = operator_seed;
  o.truth_seed = truth_seed;
  test::ControlledRig rig(o);
  std::vector<double> out;
  for (int k = 0; k < 300; ++k) {  // 3 s, sampled every 10 ms
    rig.scheduler().run_for(10'000'000);
    for (int a = 0; a < kRigArms; ++a) {
      const RigVector q = rig.world().q(a);
      const RigVector qd = rig.world().qd(a);
      out.insert(out.end(), q.begin(), q.end());
      out.insert(out.end(), qd.begin(), qd.end());
      out.push_back(rig.world().wrist_motor(a, 0).temperature_c());
      out.push_back(rig.world().grasp_lever_deg(a));
    }
  }
  return out;
}

TEST(Scheduler, SameSeedGivesBitIdenticalTrajectories) {
  const auto a = trajectory(7, 1);
  const auto b = trajectory(7, 1);
  const auto c = trajectory(8, 1);
  const auto d = trajectory(7, 2);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  EXPECT_NE(std::memcmp(a.data(), c.data(), a.size() * sizeof(double)), 0);
  EXPECT_NE(std::memcmp(a.data(), d.data(), a.size() * sizeof(double)), 0);
}

}  // namespace
}  // namespace openmaster::sim
