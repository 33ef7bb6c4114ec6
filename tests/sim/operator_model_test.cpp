// Operator model with the leader's controllers in the loop: tracking of the scripted bench
// motions, clutch re-centring distances, procedure statistics, letting go.
#include "sim/operator_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <vector>

#include "core/config.hpp"
#include "leader_test_harness.hpp"

namespace openmaster::sim {
namespace {

struct Tracking {
  double mean_mm = 0, p95_mm = 0, max_mm = 0, path_mm = 0;
};

Tracking track(OperatorScript script, double duration_s) {
  test::ControlledRig::Options o;
  o.op.script = script;
  o.op.duration_s = duration_s;
  test::ControlledRig rig(o);
  std::vector<double> err;
  err.reserve(static_cast<std::size_t>(duration_s * 200));
  core::Vec3 last = rig.world().X_WT(kArmRight).translation();
  Tracking r;
  for (int k = 0; k < static_cast<int>(duration_s * 200); ++k) {
    rig.scheduler().run_for(5'000'000);
    for (int a = 0; a < kRigArms; ++a) {
      const core::Vec3 p = rig.world().X_WT(a).translation();
      err.push_back(1e3 * (rig.op().truth(a).X_WH.translation() - p).norm());
    }
    const core::Vec3 p = rig.world().X_WT(kArmRight).translation();
    r.path_mm += 1e3 * (p - last).norm();
    last = p;
  }
  std::sort(err.begin(), err.end());
  for (double e : err) r.mean_mm += e / static_cast<double>(err.size());
  r.p95_mm = err[static_cast<std::size_t>(0.95 * static_cast<double>(err.size()))];
  r.max_mm = err.back();
  return r;
}

TEST(OperatorModel, TracksTheBenchMotionsWithControllersInTheLoop) {
  const struct {
    OperatorScript s;
    const char* name;
  } cases[] = {{OperatorScript::kLine, "line"},
               {OperatorScript::kCircle, "circle"},
               {OperatorScript::kFree, "free"}};
  for (const auto& c : cases) {
    const Tracking t = track(c.s, 40.0);
    std::printf(
        "%-6s 40 s: hand-target → tool-point error mean %.2f mm, p95 %.2f mm, max %.2f mm;"
        " right tool path %.0f mm\n",
        c.name, t.mean_mm, t.p95_mm, t.max_mm, t.path_mm);
    EXPECT_LT(t.mean_mm, 5.0) << c.name;
    EXPECT_LT(t.p95_mm, 10.0) << c.name;
    EXPECT_GT(t.path_mm, 200.0) << c.name << ": the handle must actually move";
  }
}

TEST(OperatorModel, ClutchTrialsProduceTheRequestedRecentring) {
  test::ControlledRig::Options o;
  o.op.script = OperatorScript::kClutchTrials;
  test::ControlledRig rig(o);
  const auto& plans = rig.op().recentres();
  ASSERT_EQ(plans.size(), 8U);  // 4 trials × 2 hands
  std::array<bool, kRigArms> prev{};
  std::array<core::Vec3, kRigArms> at_release{};
  std::array<int, kRigArms> trial{};
  std::array<double, kRigArms> speed_at_press{};
  int checked = 0;
  while (rig.op().script_time_s(rig.clock().now_ns()) < rig.op().duration_s()) {
    rig.scheduler().step();
    for (int a = 0; a < kRigArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      const bool engaged = rig.op().truth(a).engaged_intent;
      const core::Vec3 p = rig.world().X_WT(a).translation();
      if (prev[i] && !engaged) at_release[i] = p;
      if (!prev[i] && engaged && rig.op().script_time_s(rig.clock().now_ns()) > 1.0) {
        // Find this arm's trial plan.
        int n = 0;
        for (const RecentrePlan& plan : plans) {
          if (plan.arm != a || n++ != trial[i]) continue;
          const double moved = (p - at_release[i]).norm();
          std::printf("arm %d trial %d: requested %.1f mm, tool point moved %.1f mm\n", a, trial[i],
                      1e3 * plan.requested_m, 1e3 * moved);
          EXPECT_NEAR(moved, plan.requested_m, 0.1 * plan.requested_m);
          EXPECT_GE(plan.requested_m, 0.075);
          EXPECT_LE(plan.requested_m, 0.14);
          ++checked;
        }
        speed_at_press[i] = rig.op().truth(a).v_WH.norm();
        EXPECT_GT(speed_at_press[i], 0.01) << "re-engaged while the hand is still moving";
        ++trial[i];
      }
      prev[i] = engaged;
    }
  }
  EXPECT_EQ(checked, 8);
}

TEST(OperatorModel, ProcedureHasTheConfiguredClutchAndGripRates) {
  core::SimClock clock;
  LeaderWorld world(LeaderWorldConfig{}, OPENMASTER_SOURCE_DIR);
  OperatorConfig c;
  c.script = OperatorScript::kProcedure;
  c.duration_s = 600.0;
  c.clutch_rate_per_min = 3.0;
  c.grip_rate_per_min = 8.0;
  OperatorModel op(world, c);
  int releases = 0;
  double median_request = 0;
  std::vector<double> req;
  for (const auto& p : op.recentres()) {
    if (p.arm != 0) continue;
    ++releases;
    req.push_back(p.requested_m);
  }
  std::sort(req.begin(), req.end());
  median_request = req[req.size() / 2];
  // Grip movements: count lever closures by sampling the plan through the truth channel.
  op.start(0);
  int grips = 0;
  bool closed = false;
  for (int k = 0; k < 600 * 100; ++k) {
    op.update(static_cast<int64_t>(k) * 10'000'000);
    const bool now_closed = op.truth(0).lever_deg > 0.3 * c.lever_travel_deg;
    if (now_closed && !closed) ++grips;
    closed = now_closed;
  }
  std::printf("procedure 10 min: %d releases (%.1f/min), median re-centring %.1f mm, %d grips\n",
              releases, releases / 10.0, 1e3 * median_request, grips);
  EXPECT_NEAR(releases / 10.0, 3.0, 1.5);
  EXPECT_NEAR(grips / 10.0, 8.0, 3.0);
  EXPECT_NEAR(median_request, c.recentre_median_m, 0.4 * c.recentre_median_m);
}

// The instrument follows the hand only while engaged: over a long procedure its offset from the
// start is the sum of the engaged hand displacements. Two hours of plan (sampled through the
// truth channel, no physics stepped) keep it inside the configured bound, and the plan is the
// same for the same seed.
TEST(OperatorModel, LongProcedureKeepsTheInstrumentInsideItsBound) {
  LeaderWorld world(LeaderWorldConfig{}, OPENMASTER_SOURCE_DIR);
  OperatorConfig c;
  c.script = OperatorScript::kProcedure;
  c.duration_s = 7200.0;
  c.seed = 11;
  OperatorModel op(world, c);
  OperatorModel same(world, c);
  op.start(0);
  same.start(0);
  // Sampled every 20 ms; a step in which a pedal changes is walked again in 10 µs steps, so the
  // displacement of a re-centring that continues after the pedal press is split where it engages.
  constexpr int64_t kStepNs = 20'000'000;
  constexpr int64_t kFineNs = 10'000;
  std::array<core::Vec3, kRigArms> instr{core::Vec3::Zero(), core::Vec3::Zero()};
  std::array<core::Vec3, kRigArms> prev{};
  std::array<bool, kRigArms> prev_engaged{false, false};
  std::array<double, kRigArms> max_instr{0, 0}, max_hand{0, 0};
  std::array<core::Vec3, kRigArms> p0{};
  for (int a = 0; a < kRigArms; ++a) p0[a] = op.target(a, 0.0).translation();
  prev = p0;
  std::array<core::Vec3, kRigArms> p{};
  std::array<bool, kRigArms> engaged{};
  auto sample = [&](int64_t t) {
    op.update(t);
    for (int a = 0; a < kRigArms; ++a) {
      p[a] = op.truth(a).X_WH.translation();
      engaged[a] = op.truth(a).engaged_intent;
    }
  };
  auto accumulate = [&] {
    for (int a = 0; a < kRigArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      if (engaged[i]) instr[i] += p[i] - prev[i];
      prev[i] = p[i];
      max_instr[i] = std::max(max_instr[i], instr[i].norm());
      max_hand[i] = std::max(max_hand[i], (p[i] - p0[i]).norm());
    }
  };
  int engaged_samples = 0;
  int transitions = 0;
  for (int64_t t = kStepNs; t < core::s_to_ns(c.duration_s); t += kStepNs) {
    sample(t);
    if (engaged != prev_engaged) {
      ++transitions;
      for (int64_t tf = t - kStepNs + kFineNs; tf <= t; tf += kFineNs) {
        sample(tf);
        accumulate();
      }
    } else {
      accumulate();
    }
    prev_engaged = engaged;
    for (int a = 0; a < kRigArms; ++a) engaged_samples += engaged[static_cast<std::size_t>(a)];
    if (t % core::s_to_ns(600.0) == 0) {
      for (int a = 0; a < kRigArms; ++a) {
        const double ts = core::ns_to_s(t);
        ASSERT_EQ(op.target(a, ts).translation(), same.target(a, ts).translation()) << ts;
      }
    }
  }
  EXPECT_GT(transitions, 2 * 2 * 100);  // both hands released and re-engaged many times
  std::printf(
      "procedure 2 h: largest instrument offset %.1f / %.1f mm (hand), bound %.0f mm; "
      "largest hand offset %.1f / %.1f mm\n",
      1e3 * max_instr[0], 1e3 * max_instr[1], 1e3 * c.instrument_radius_m, 1e3 * max_hand[0],
      1e3 * max_hand[1]);
  EXPECT_GT(engaged_samples, 0.6 * 2 * 7200 / 0.02);  // mostly engaged, as a procedure is
  for (int a = 0; a < kRigArms; ++a) {
    // Within the bound, up to the 10 µs split of each engagement (≤ 2 µm each).
    EXPECT_LE(max_instr[static_cast<std::size_t>(a)], c.instrument_radius_m + 1e-3);
    // Not trivially bounded: the instrument explores its work volume.
    EXPECT_GT(max_instr[static_cast<std::size_t>(a)], 0.6 * c.instrument_radius_m);
    EXPECT_LT(max_hand[static_cast<std::size_t>(a)], 0.25);
  }
  // Another seed plans other moves.
  c.seed = 12;
  OperatorModel other(world, c);
  other.start(0);
  EXPECT_NE(other.target(0, 600.0).translation(), op.target(0, 600.0).translation());
}

TEST(OperatorModel, LettingGoRemovesTheHandWrench) {
  test::ControlledRig::Options o;
  o.op.script = OperatorScript::kLine;
  o.op.let_go_at_s = 3.0;
  test::ControlledRig rig(o);
  rig.scheduler().run_for(core::s_to_ns(2.9));
  EXPECT_TRUE(rig.op().truth(kArmRight).holding);
  EXPECT_GT(rig.op().truth(kArmRight).force_W.norm(), 0.0);
  rig.scheduler().run_for(core::s_to_ns(0.2));
  EXPECT_FALSE(rig.op().truth(kArmRight).holding);
  EXPECT_EQ(rig.op().truth(kArmRight).force_W.norm(), 0.0);
  EXPECT_EQ(rig.op().truth(kArmRight).lever_deg, 0.0);
}

TEST(OperatorModel, HandsOnOffsetMovesTheHandleAndOverridesPedalAndLever) {
  test::ControlledRig::Options o;
  o.op.script = OperatorScript::kHold;
  o.op.duration_s = 10.0;
  test::ControlledRig rig(o);
  rig.scheduler().run_for(1'000'000'000);  // settle 1 s
  const core::Vec3 p0 = rig.world().X_WT(kArmRight).translation();
  const core::Vec3 pl0 = rig.world().X_WT(kArmLeft).translation();
  HandsOnInput in;
  in.offset_W_m = core::Vec3(0.03, -0.02, 0.01);
  in.pedal = 0;
  in.lever_deg = 10.0;
  rig.op().set_hands_on(kArmRight, in);
  rig.scheduler().run_for(3'000'000'000);
  const core::Vec3 moved = rig.world().X_WT(kArmRight).translation() - p0;
  const double left_moved_mm = 1e3 * (rig.world().X_WT(kArmLeft).translation() - pl0).norm();
  std::printf("hands-on offset 30/-20/10 mm: handle moved %.1f/%.1f/%.1f mm (left %.2f mm)\n",
              1e3 * moved.x(), 1e3 * moved.y(), 1e3 * moved.z(), left_moved_mm);
  EXPECT_LT(1e3 * (moved - in.offset_W_m).norm(), 3.0);
  EXPECT_LT(left_moved_mm, 1.0);
  const OperatorTruth& t = rig.op().truth(kArmRight);
  EXPECT_LT((t.X_WH.translation() - (p0 + in.offset_W_m)).norm(), 2e-3);
  EXPECT_FALSE(t.engaged_intent);  // the hold script presses the pedal; overridden
  EXPECT_TRUE(rig.op().truth(kArmLeft).engaged_intent);
  EXPECT_DOUBLE_EQ(t.lever_deg, 10.0);
}

TEST(OperatorModel, RejectsInconsistentConfig) {
  LeaderWorld world(LeaderWorldConfig{}, OPENMASTER_SOURCE_DIR);
  OperatorConfig c;
  c.recentre_min_m = 0.2;
  c.recentre_max_m = 0.1;
  EXPECT_THROW(OperatorModel(world, c), core::ConfigError);
  OperatorConfig d;
  d.instrument_radius_m = 0.0;
  EXPECT_THROW(OperatorModel(world, d), core::ConfigError);
}

}  // namespace
}  // namespace openmaster::sim
