// Master-state estimation and gravity compensation on the real console-arm model
// (models/console_arm.urdf), plus the conversion into link::MasterState.
#include <gtest/gtest.h>

#include <random>

#include "leader/console_model.hpp"
#include "leader/master_state.hpp"
#include "link/messages.hpp"
#include "model/model_config.hpp"

namespace openmaster::leader {
namespace {

std::string urdf_dir() { return OPENMASTER_SOURCE_DIR; }

static_assert(sample_flags::kValid == link::master_flags::kValid);
static_assert(sample_flags::kWristOk == link::master_flags::kWristOk);
static_assert(sample_flags::kGraspOk == link::master_flags::kGraspOk);
static_assert(sample_flags::kArmOk == link::master_flags::kArmOk);
static_assert(kSampleVersion == link::kMasterStateVersion);

ConsoleVector random_q(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ConsoleVector q;
  for (int i = 0; i < kConsoleJoints; ++i) q[i] = u(rng);
  q[1] = 0.5 + 0.5 * u(rng);   // joint2 ∈ [0, π]
  q[2] = -1.0 + 0.5 * u(rng);  // joint3 ∈ [−2.97, 0]
  return q;
}

TEST(ConsoleModel, GravityOfTheRealChainIsCancelledWithUnitScale) {
  const model::ArmModelConfig mc;
  ConsoleModel m(mc, urdf_dir());
  ArmControlConfig c;
  c.gravity_scale.fill(1.0);
  c.bias_torque_nm.fill(0.0);
  c.torque_limit_nm.fill(100.0);
  ArmController ctl(c, m);
  // Independent check: the held torque is the gradient of the potential energy V(q).
  const model::Chain& chain = m.chain();
  model::Workspace ws(chain);
  auto potential = [&](const model::VectorX& q) {
    model::forward_kinematics(chain, ws, q);
    double V = 0.0;
    for (int i = 0; i < chain.dof(); ++i) {
      V -= chain.joint(i).mass *
           chain.gravity_B().dot(ws.X_BJ[static_cast<std::size_t>(i)] * chain.joint(i).com);
    }
    return V;
  };
  std::mt19937 rng(5);
  double wrist_effect = 0.0;
  for (int s = 0; s < 20; ++s) {
    const ConsoleVector q = random_q(rng);
    devices::ArmFeedback fb;
    fb.stamp_ns = s * 5'000'000;
    fb.status_bits = devices::arm_status::kEnabled;
    for (int j = 0; j < 6; ++j) fb.q_rad[static_cast<std::size_t>(j)] = q[j];
    devices::MitCommand cmd;
    (void)ctl.update(fb, {q[6], q[7]}, fb.stamp_ns, cmd);
    ASSERT_TRUE(ctl.status().ok);
    for (int i = 0; i < 6; ++i) {
      model::VectorX qp = q, qm = q;
      qp[i] += 1e-6;
      qm[i] -= 1e-6;
      EXPECT_NEAR(cmd.tau_ff_nm[static_cast<std::size_t>(i)],
                  (potential(qp) - potential(qm)) / 2e-6, 1e-7);
    }
    // The wrist posture enters g(q1..q6).
    devices::MitCommand other;
    (void)ctl.update(fb, {q[6] + 1.0, q[7] - 1.0}, fb.stamp_ns, other);
    for (std::size_t i = 0; i < 6; ++i) {
      wrist_effect = std::max(wrist_effect, std::abs(other.tau_ff_nm[i] - cmd.tau_ff_nm[i]));
    }
  }
  EXPECT_GT(wrist_effect, 1e-3);
}

TEST(ConsoleModel, RejectsAChainWithoutEightJoints) {
  model::ArmModelConfig mc;
  mc.tip_link = "link6";
  EXPECT_THROW(ConsoleModel(mc, urdf_dir()), std::exception);
}

struct Fixture {
  model::ArmModelConfig mc;
  ConsoleModel kin{mc, urdf_dir()};
  core::Pose X_WB = pose_from_xyz_rpy({0.3, -0.2, 0.8}, {0.0, 0.0, 0.5});
  MasterStateEstimator est{Side::kLeft, X_WB, kin};
  devices::ArmFeedback arm;
  ArmStatus arm_status;
  GraspStatus grasp;
  ClutchStatus clutch;
  EstimatorInput in;
  Fixture() {
    arm.stamp_ns = 100;
    arm.q_rad = {0.2, 0.8, -1.2, 0.3, -0.4, 0.5};
    arm_status.ok = true;
    grasp.ok = true;
    grasp.grasp = 0.4;
    grasp.stamp_ns = 90;
    clutch.engaged = true;
    in.now_ns = 1000;
    in.arm = &arm;
    in.arm_status = &arm_status;
    in.wrist_rad = {0.3, -0.6};
    in.wrist_ok = {true, true};
    in.wrist_stamp_ns = {95, 97};
    in.grasp = &grasp;
    in.clutch = &clutch;
  }
};

TEST(MasterStateEstimator, ToolPoseThroughAllEightJoints) {
  Fixture f;
  const auto& s = f.est.update(f.in);
  model::Workspace ws(f.kin.chain());
  model::VectorX q(8);
  q << 0.2, 0.8, -1.2, 0.3, -0.4, 0.5, 0.3, -0.6;
  const core::Pose X_WT = f.X_WB * model::tool_pose(f.kin.chain(), ws, q);
  EXPECT_NEAR(s.position_W_m[0], X_WT.translation().x(), 1e-12);
  EXPECT_NEAR(s.position_W_m[1], X_WT.translation().y(), 1e-12);
  EXPECT_NEAR(s.position_W_m[2], X_WT.translation().z(), 1e-12);
  const core::Quat qt(X_WT.linear());
  const core::Quat qs(s.orientation_W_xyzw[3], s.orientation_W_xyzw[0], s.orientation_W_xyzw[1],
                      s.orientation_W_xyzw[2]);
  EXPECT_NEAR(qs.angularDistance(qt), 0.0, 1e-9);
  EXPECT_EQ(s.flags, 0x0F);
  EXPECT_EQ(s.side, 1);
  EXPECT_EQ(s.clutch, 1);
  EXPECT_DOUBLE_EQ(s.grasp, 0.4);
  EXPECT_DOUBLE_EQ(s.wrist_rad[1], -0.6);
  EXPECT_EQ(s.stamp_ns, 1000);
  EXPECT_EQ(s.arm_stamp_ns, 100);
  EXPECT_EQ(s.wrist_stamp_ns, 95);
  EXPECT_EQ(s.grasp_stamp_ns, 90);
  // The wrist moves the tool frame (orientation), so q7/q8 really enter the FK.
  const std::array<double, 4> before = s.orientation_W_xyzw;
  f.in.wrist_rad = {-0.5, 0.4};
  const auto& s2 = f.est.update(f.in);
  EXPECT_GT(std::abs(s2.orientation_W_xyzw[0] - before[0]) +
                std::abs(s2.orientation_W_xyzw[1] - before[1]),
            0.05);
  EXPECT_EQ(s2.seq, s.seq);  // same object; seq advanced
  EXPECT_EQ(s2.seq, 1U);
}

TEST(MasterStateEstimator, FlagsFollowTheInputs) {
  Fixture f;
  const auto first = f.est.update(f.in);
  // Arm faulted: valid and arm-ok cleared, pose held.
  f.arm_status.ok = false;
  f.arm.q_rad[0] += 0.5;
  auto s = f.est.update(f.in);
  EXPECT_EQ(s.flags & sample_flags::kArmOk, 0);
  EXPECT_EQ(s.flags & sample_flags::kValid, 0);
  EXPECT_EQ(s.position_W_m, first.position_W_m);
  EXPECT_NE(s.flags & sample_flags::kWristOk, 0);
  f.arm_status.ok = true;
  // Wrist axis 2 bad: wrist-ok cleared, last wrist angles kept.
  f.in.wrist_ok[1] = false;
  f.in.wrist_rad = {9.0, 9.0};
  s = f.est.update(f.in);
  EXPECT_EQ(s.flags, sample_flags::kValid | sample_flags::kArmOk | sample_flags::kGraspOk);
  EXPECT_DOUBLE_EQ(s.wrist_rad[0], 0.3);
  f.in.wrist_ok[1] = true;
  f.in.wrist_rad = {0.3, -0.6};
  // Grasp stale.
  f.grasp.ok = false;
  f.grasp.grasp = 0.9;
  s = f.est.update(f.in);
  EXPECT_EQ(s.flags & sample_flags::kGraspOk, 0);
  EXPECT_DOUBLE_EQ(s.grasp, 0.4);
  // Released.
  f.clutch.engaged = false;
  EXPECT_EQ(f.est.update(f.in).clutch, 0);
  EXPECT_EQ(f.est.sample().seq, 4U);
}

TEST(MasterStateEstimator, ConvertsFieldForFieldIntoLinkMasterState) {
  Fixture f;
  const auto& s = f.est.update(f.in);
  link::MasterState m;
  to_master_state(s, m);
  EXPECT_EQ(m.stamp_ns, s.stamp_ns);
  EXPECT_EQ(m.seq, s.seq);
  EXPECT_EQ(m.side, link::Side::kLeft);
  EXPECT_EQ(m.clutch, s.clutch);
  EXPECT_EQ(m.flags, s.flags);
  EXPECT_EQ(m.flags, link::master_flags::kAll);
  EXPECT_EQ(m.version, link::kMasterStateVersion);
  EXPECT_EQ(m.position_W_m, s.position_W_m);
  EXPECT_EQ(m.orientation_W_xyzw, s.orientation_W_xyzw);
  EXPECT_EQ(m.wrist_rad, s.wrist_rad);
  EXPECT_EQ(m.grasp, s.grasp);
}

}  // namespace
}  // namespace openmaster::leader
