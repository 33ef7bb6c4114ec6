// Released leader arm: with S_g/τ_b calibrated for the seeded truth the compensated arm stays
// where the hand left it; with S_g = 1 (raw URDF gravity) it sags — why the scale factors exist.
#include <gtest/gtest.h>

#include <cstdio>

#include "leader_test_harness.hpp"

namespace openmaster::sim {
namespace {

struct DriftResult {
  double drift_m[kRigArms];
};

DriftResult run_released(bool calibrated) {
  test::ControlledRig::Options o;
  o.calibrated = calibrated;
  o.op.script = OperatorScript::kHold;
  o.op.let_go_at_s = 0.5;  // the hand lets go of both handles
  o.op.duration_s = 12.0;
  test::ControlledRig rig(o);
  rig.scheduler().run_for(core::s_to_ns(1.0));  // settle after the release
  EXPECT_FALSE(rig.op().truth(kArmRight).holding);
  Pose X0[kRigArms];
  for (int a = 0; a < kRigArms; ++a) X0[a] = rig.world().X_WT(a);
  rig.scheduler().run_for(core::s_to_ns(10.0));
  DriftResult r{};
  for (int a = 0; a < kRigArms; ++a) {
    r.drift_m[a] = (rig.world().X_WT(a).translation() - X0[a].translation()).norm();
    EXPECT_TRUE(rig.arm(a).status().ok);
  }
  return r;
}

TEST(LeaderDrift, CalibratedArmStaysWhereReleasedUncalibratedSags) {
  const DriftResult cal = run_released(true);
  const DriftResult raw = run_released(false);
  for (int a = 0; a < kRigArms; ++a) {
    std::printf("arm %d: tool-point drift over 10 s: calibrated %.3f mm, S_g = 1: %.1f mm\n", a,
                1e3 * cal.drift_m[a], 1e3 * raw.drift_m[a]);
    EXPECT_LT(cal.drift_m[a], 0.005);
    EXPECT_GT(raw.drift_m[a], 0.02);
    EXPECT_GT(raw.drift_m[a], 10.0 * cal.drift_m[a]);
  }
}

TEST(LeaderDrift, CalibrationRecoversTheDriveScale) {
  // The fitted S_g of joints with gravity reflects 1/drive scale × the mass error, so it is far
  // from 1 where the drive is weak: the seeded gap is what S_g absorbs.
  test::ControlledRig::Options o;
  o.op.script = OperatorScript::kHold;
  test::ControlledRig rig(o);
  for (std::size_t j = 1; j < 3; ++j) {
    const double expected = 1.0 / rig.world().drive_scale(kArmRight)[j];
    EXPECT_NEAR(rig.S_g(kArmRight)[j], expected, 0.15 * expected) << "joint " << j + 1;
  }
}

}  // namespace
}  // namespace openmaster::sim
