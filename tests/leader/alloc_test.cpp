// One full 200 Hz operator-side cycle allocates nothing: arm controller (real console-arm model),
// both wrist axes, grasp, clutch and the master-state estimator.
#include <gtest/gtest.h>

#include "leader/arm_controller.hpp"
#include "leader/console_model.hpp"
#include "leader/grasp.hpp"
#include "leader/master_state.hpp"
#include "leader/wrist_controller.hpp"
#include "link/messages.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::leader {
namespace {

TEST(LeaderCycle, OneFullCycleDoesNotAllocate) {
  const LeaderConfig config =
      load_leader_config(std::string(OPENMASTER_SOURCE_DIR) + "/config/leader_right.yaml");
  ConsoleModel model(config.model, OPENMASTER_SOURCE_DIR);
  ConsoleModel fk_model(config.model, OPENMASTER_SOURCE_DIR);
  ArmController arm(config.arm, model);
  WristAxisController w7(config.wrist, 0), w8(config.wrist, 1);
  GraspNormalizer grasp(config.grasp);
  ClutchDebouncer clutch(config.clutch);
  MasterStateEstimator est(
      config.side, pose_from_xyz_rpy(config.placement.base_xyz_m, config.placement.base_rpy_rad),
      fk_model);

  devices::ArmFeedback afb;
  afb.q_rad = {0.1, 0.9, -1.1, 0.2, -0.3, 0.4};
  afb.qd_rad_s = {0.1, -0.2, 0.3, 0.5, -0.1, 0.2};
  afb.status_bits = devices::arm_status::kEnabled;
  devices::WristFeedback f7, f8;
  f7.velocity_rad_s = 1.0;
  f8.velocity_rad_s = -0.8;
  devices::GraspSample gs;
  devices::MitCommand cmd;
  link::MasterState out;

  auto cycle = [&](int64_t t) {
    afb.stamp_ns = t;
    f7.stamp_ns = f8.stamp_ns = gs.stamp_ns = t;
    f7.angle_rad += 0.005;
    f8.angle_rad -= 0.004;
    gs.angle_deg = 5.0 + 1e-9 * static_cast<double>(t % 1'000'000'000);
    const std::array<double, 2> q_w{w7.joint_angle(f7.angle_rad), w8.joint_angle(f8.angle_rad)};
    (void)w7.update(f7, q_w, t);
    (void)w8.update(f8, q_w, t);
    const auto& as = arm.update(afb, q_w, t, cmd);
    const auto& g = grasp.update(gs, true, t);
    clutch.push({t, true});
    const auto& c = clutch.update(t, t);
    EstimatorInput in;
    in.now_ns = t;
    in.arm = &afb;
    in.arm_status = &as;
    in.wrist_rad = q_w;
    in.wrist_ok = {w7.status().ok, w8.status().ok};
    in.wrist_stamp_ns = {f7.stamp_ns, f8.stamp_ns};
    in.grasp = &g;
    in.clutch = &c;
    to_master_state(est.update(in), out);
  };
  for (int k = 0; k < 20; ++k) cycle(k * 5'000'000);  // warm up (gate open, clutch engaged)
  ASSERT_EQ(out.flags, link::master_flags::kAll);
  ASSERT_EQ(out.clutch, 1);
  ASSERT_GT(std::abs(w7.status().command_a), 0.1);

  openmaster::test::AllocGuard guard;
  for (int k = 20; k < 220; ++k) cycle(k * 5'000'000);
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_EQ(out.flags, link::master_flags::kAll);
}

}  // namespace
}  // namespace openmaster::leader
