// Lockstep scheduler: node rates and order on simulated time, pacing, determinism of whole runs.
#include "sim/scheduler.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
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
  core::SimClock clock;
  SchedulerConfig c;
  c.pacing = Pacing::kWallClock;
  c.real_time_factor = 2.0;
  LockstepScheduler s(clock, c);
  const auto t0 = std::chrono::steady_clock::now();
  s.run_for(core::s_to_ns(0.1));  // 0.1 s simulated at 2× → ≥ 50 ms wall
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(wall, 0.048);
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
