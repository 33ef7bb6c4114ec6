// Leader rig world: built from the same URDF/loader as the controllers, seeded truth, drives,
// friction, determinism.
#include "sim/leader_world.hpp"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "leader/config.hpp"
#include "model/chain.hpp"

namespace openmaster::sim {
namespace {

LeaderWorldConfig test_config() {
  LeaderWorldConfig c;
  return c;
}

TEST(LeaderWorld, BuildsBothArmsFromTheControllerChain) {
  LeaderWorld w(test_config(), OPENMASTER_SOURCE_DIR);
  EXPECT_EQ(w.nominal_chain().dof(), kRigArmDof);
  EXPECT_EQ(w.mj_model()->nv, 2 * kRigArmDof);
  EXPECT_EQ(w.mj_model()->nu, 0);
  // The MuJoCo tool pose equals the model's FK of the TRUE chain (same kinematics), and the
  // nominal chain has identical kinematics (only inertials differ).
  for (int a = 0; a < kRigArms; ++a) {
    const RigVector q = w.q(a);
    model::VectorX qv(kRigArmDof);
    for (int i = 0; i < kRigArmDof; ++i) qv[i] = q[static_cast<std::size_t>(i)];
    model::Workspace ws(w.nominal_chain());
    const Pose X_BT = model::tool_pose(w.nominal_chain(), ws, qv);
    const Pose X_WT = w.X_WT(a);
    EXPECT_LT((w.X_WB(a) * X_BT).translation().isApprox(X_WT.translation(), 1e-9) ? 0 : 1, 1);
    EXPECT_LT(((w.X_WB(a) * X_BT).linear() - X_WT.linear()).norm(), 1e-9);
  }
}

TEST(LeaderWorld, TruthDiffersFromTheModelBySeededAmounts) {
  LeaderWorldConfig c = test_config();
  LeaderWorld w1(c, OPENMASTER_SOURCE_DIR);
  LeaderWorld w2(c, OPENMASTER_SOURCE_DIR);
  c.truth.seed = 2;
  LeaderWorld w3(c, OPENMASTER_SOURCE_DIR);
  for (int i = 0; i < 6; ++i) {
    const auto s = static_cast<std::size_t>(i);
    EXPECT_EQ(w1.drive_scale(0)[s], w2.drive_scale(0)[s]);
    EXPECT_NE(w1.drive_scale(0)[s], w3.drive_scale(0)[s]);
    EXPECT_GE(w1.drive_scale(0)[s], c.truth.drive_scale_range[0]);
    EXPECT_LE(w1.drive_scale(0)[s], c.truth.drive_scale_range[1]);
    EXPECT_NE(w1.drive_scale(0)[s], w1.drive_scale(1)[s]);
  }
  double mass_nominal = 0, mass_true = 0;
  for (const auto& j : w1.nominal_chain().joints()) mass_nominal += j.mass;
  for (const auto& j : w1.true_chain(0).joints()) mass_true += j.mass;
  EXPECT_NE(mass_nominal, mass_true);
  EXPECT_NEAR(mass_true, mass_nominal, 0.1 * mass_nominal);
}

TEST(LeaderWorld, UnpoweredArmFallsAndTrueGravityHoldsIt) {
  LeaderWorld w(test_config(), OPENMASTER_SOURCE_DIR);
  const Pose X0 = w.X_WT(kArmRight);
  for (int k = 0; k < 500; ++k) w.step();
  const double fall = (w.X_WT(kArmRight).translation() - X0.translation()).norm();
  EXPECT_GT(fall, 0.02) << "an unpowered arm must sag";

  // Commanding exactly the true gravity divided by the drive scale holds the arm.
  w.reset();
  for (int k = 0; k < 2000; ++k) {
    devices::MitCommand cmd;
    const RigVector g = w.true_gravity(kArmRight);
    for (std::size_t j = 0; j < 6; ++j) cmd.tau_ff_nm[j] = g[j] / w.drive_scale(kArmRight)[j];
    w.set_mit_command(kArmRight, cmd);
    w.step();
  }
  EXPECT_LT((w.X_WT(kArmRight).translation() - X0.translation()).norm(), 1e-3);
}

TEST(LeaderWorld, WristFrictionExceedsGravityYetBreaksAwayInsideTheCurrentLimit) {
  // At the calibration arm posture (home) and the leader's 13 break-away postures: stiction
  // exceeds the wrist gravity (friction-dominated, as the paper measured) and stiction + gravity
  // stays below what 1.5 A commanded delivers, so every posture can be calibrated.
  LeaderWorld w(test_config(), OPENMASTER_SOURCE_DIR);
  const auto& t = w.config().truth;
  const auto& m = w.config().wrist_motor;
  const double tau_limit = m.kt_nm_per_a * m.delivered_ratio * m.current_limit_a;
  RigVector q = w.config().arms[kArmRight].q0_rad;
  double max_g[2] = {0, 0};
  for (const auto& p : leader::default_breakaway_table()) {
    q[6] = p.q_rad[0];
    q[7] = p.q_rad[1];
    w.set_state(kArmRight, q, RigVector{});
    const RigVector g = w.true_gravity(kArmRight);
    for (int a = 0; a < 2; ++a) {
      max_g[a] = std::max(max_g[a], std::abs(g[static_cast<std::size_t>(6 + a)]));
    }
  }
  for (int a = 0; a < 2; ++a) {
    const double s = t.wrist_stiction_nm[static_cast<std::size_t>(a)];
    EXPECT_GT(s, max_g[a]) << "axis " << a;
    EXPECT_LT(s + max_g[a], 0.97 * tau_limit) << "axis " << a;
    EXPECT_GT(max_g[a], 0.0);
  }
  // Over the whole wrist workspace (q5, q6 tilt the wrist base) gravity on q7 can exceed the
  // stiction: there the released handle is held by the operator, not by friction.
  double ws_max[2] = {0, 0};
  for (double q5 = -1.2; q5 <= 1.2; q5 += 0.6) {
    for (double q6 = -2.0; q6 <= 2.0; q6 += 0.5) {
      for (double q7 = -1.5; q7 <= 1.5; q7 += 0.25) {
        for (double q8 = -1.5; q8 <= 1.5; q8 += 0.25) {
          q[4] = q5;
          q[5] = q6;
          q[6] = q7;
          q[7] = q8;
          w.set_state(kArmRight, q, RigVector{});
          const RigVector g = w.true_gravity(kArmRight);
          for (int a = 0; a < 2; ++a) {
            ws_max[a] = std::max(ws_max[a], std::abs(g[static_cast<std::size_t>(6 + a)]));
          }
        }
      }
    }
  }
  std::printf(
      "wrist gravity at the calibration postures: max q7 %.4f N·m, q8 %.4f N·m (stiction %.3f / "
      "%.3f, torque at 1.5 A %.4f N·m); over the wrist workspace max q7 %.4f, q8 %.4f N·m\n",
      max_g[0], max_g[1], t.wrist_stiction_nm[0], t.wrist_stiction_nm[1], tau_limit, ws_max[0],
      ws_max[1]);
}

TEST(LeaderWorld, SameInputsGiveBitIdenticalStates) {
  auto run = [](std::vector<double>& out) {
    LeaderWorld w(test_config(), OPENMASTER_SOURCE_DIR);
    for (int k = 0; k < 1000; ++k) {
      w.wrist_motor(0, 0).command(0.8 * std::sin(0.01 * k));
      w.set_handle_wrench(1, core::Vec3(std::cos(0.003 * k), 0.5, -1.0), core::Vec3::Zero(),
                          w.X_WT(1).translation());
      w.step();
    }
    const mjData* d = w.mj_data();
    const mjModel* m = w.mj_model();
    out.assign(d->qpos, d->qpos + m->nq);
    out.insert(out.end(), d->qvel, d->qvel + m->nv);
  };
  std::vector<double> a, b;
  run(a);
  run(b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

}  // namespace
}  // namespace openmaster::sim
