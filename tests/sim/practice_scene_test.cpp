// The practice scene of the simulated follower: articulated instruments whose jaws hold a piece by
// contact friction only, a soft sac, pieces and a target zone (src/sim/practice_scene.hpp). The
// arms are driven by the real RCM controller (src/follower) towards tip targets at 200 Hz, as the
// endpoint adapter would; everything asserted is the simulator's ground truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "follower/follower_arm.hpp"
#include "follower/rcm_controller.hpp"
#include "sim/follower_platform.hpp"
#include "sim/follower_world.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::sim {
namespace {

FollowerWorldConfig practice_config() {
  FollowerWorldConfig c;
  c.practice.enabled = true;
  return c;
}

// Both arms under RCM controllers; the test moves the grip point (between the jaws) of an arm.
class PracticeRig {
 public:
  explicit PracticeRig(const FollowerWorldConfig& c = practice_config()) : world_(c) {
    follower::FollowerConfig base;
    cfg_ = follower_config_for(base, world_);
    for (int a = 0; a < FollowerWorld::kArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      rcm_[i] = std::make_unique<follower::RcmController>(cfg_.rcm, a == 0 ? cfg_.right : cfg_.left,
                                                          cfg_.instrument);
      follower::FollowerFeedback fb;
      EXPECT_TRUE(world_.robot(a).read(fb));
      rcm_[i]->reset(fb.q_rad);
      tip_[i] = world_.truth(a).p_FI;
    }
  }

  FollowerWorld& world() { return world_; }

  // The grip point of arm a in S.
  Vec3 grip_S(int a) { return world_.X_SF(a) * world_.instrument_truth(a).grip_F; }

  // Runs for seconds; every 5 ms the tip target of arm a moves so that its grip point heads for
  // grip_goal_S at ≤ speed_m_s (the other arm holds).
  void move_grip(int a, const Vec3& grip_goal_S, double speed_m_s, double seconds) {
    const int steps = static_cast<int>(std::lround(seconds * 1000.0));
    for (int k = 0; k < steps; ++k) {
      if (k % 5 == 0) {
        const Vec3 g = grip_S(a);
        Vec3 d = grip_goal_S - g;
        const double max_step = speed_m_s * 0.005;
        if (d.norm() > max_step) d *= max_step / d.norm();
        const Vec3 d_F = world_.X_SF(a).linear().transpose() * d;
        tip_[static_cast<std::size_t>(a)] += d_F;
        // The jaws keep pointing down as the shaft pivots about the trocar.
        command(a, pointing(a, Vec3(0, 0, -1), jaw_[static_cast<std::size_t>(a)]));
      }
      step_once();
    }
  }

  void hold(double seconds) {
    const int steps = static_cast<int>(std::lround(seconds * 1000.0));
    for (int k = 0; k < steps; ++k) step_once();
  }

  void command(int a, const InstrumentCommand& c) {
    jaw_[static_cast<std::size_t>(a)] = c.jaw_rad;
    world_.set_instrument_command(a, c);
  }

  // Wrist angles that point the jaws of arm a along dir_S (the current shaft pose), rad.
  InstrumentCommand pointing(int a, const Vec3& dir_S, double jaw_rad) {
    const Vec3 d =
        (world_.X_SF(a).linear() * world_.truth(a).X_FE.linear()).transpose() * dir_S.normalized();
    InstrumentCommand c;
    c.wrist_yaw_rad = std::asin(std::clamp(d.x(), -1.0, 1.0));
    c.wrist_pitch_rad = std::atan2(-d.y(), d.z());
    c.jaw_rad = jaw_rad;
    return c;
  }

 private:
  void step_once() {
    for (int a = 0; a < FollowerWorld::kArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      link::ToolTarget tt;
      tt.hold = false;
      tt.tip_F_m = {tip_[i].x(), tip_[i].y(), tip_[i].z()};
      rcm_[i]->set_target(tt);
      follower::FollowerFeedback fb;
      EXPECT_TRUE(world_.robot(a).read(fb));
      const follower::RcmOutput& o = rcm_[i]->step(fb);
      EXPECT_TRUE(world_.robot(a).write(o.q_cmd_rad, o.qd_cmd_rad_s));
    }
    ASSERT_TRUE(world_.step(0.001));
  }

  FollowerWorld world_;
  follower::FollowerConfig cfg_;
  std::array<std::unique_ptr<follower::RcmController>, FollowerWorld::kArms> rcm_;
  std::array<Vec3, FollowerWorld::kArms> tip_{};
  std::array<double, FollowerWorld::kArms> jaw_{};
};

// Grasps piece k with arm a: jaws open and pointing down, the grip point 2 cm above the piece,
// then lowered to 6 mm above its centre (the blade tips clear the board), jaws closed.
void grasp_piece(PracticeRig& rig, int a, int k) {
  auto& w = rig.world();
  const Vec3 p = w.piece(k).p_S;
  rig.command(a, rig.pointing(a, Vec3(0, 0, -1), 0.5));
  rig.move_grip(a, p + Vec3(0, 0, 0.02), 0.05, 3.0);
  rig.move_grip(a, p + Vec3(0, 0, 0.006), 0.02, 1.5);
  rig.command(a, rig.pointing(a, Vec3(0, 0, -1), 0.0));
  rig.hold(0.5);
}

TEST(PracticeScene, TheBenchSceneHasNoneOfIt) {
  const FollowerWorld bench;
  EXPECT_FALSE(bench.practice());
  EXPECT_EQ(bench.scene_xml().find("jaw"), std::string::npos);
  EXPECT_THROW((void)bench.instrument_truth(0), std::logic_error);
  const FollowerWorld practice(practice_config());
  const std::string xml = practice.scene_xml();
  // Nothing holds a piece but contact: the only welds are the two trocars'.
  std::size_t welds = 0;
  for (auto at = xml.find("<weld"); at != std::string::npos; at = xml.find("<weld", at + 1)) {
    ++welds;
  }
  EXPECT_EQ(welds, 2u);
  EXPECT_EQ(practice.piece_count(), 3);
  EXPECT_GT(practice.tissue().elements, 20);
}

TEST(PracticeScene, AConfigOutsideItsRangeIsRefusedNamingTheKey) {
  FollowerWorldConfig c = practice_config();
  c.practice.tissue.element_radius_m = 0.2 * c.practice.tissue.spacing_m;
  try {
    const FollowerWorld w(c);
    ADD_FAILURE() << "accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("practice.tissue.element_radius_m"), std::string::npos)
        << e.what();
  }
}

// The jaw drive: a step of the command is followed at the drive's top speed (torque limit over
// damping), never faster, and reached.
TEST(PracticeScene, JawOpeningFollowsTheCommandWithinItsRateLimit) {
  PracticeRig rig;
  auto& w = rig.world();
  const auto& ic = w.config().practice.instrument;
  const double top_speed = ic.jaw_tau_max_nm / ic.jaw_damping_nms;
  rig.command(1, {0.0, 0.0, 0.0});
  rig.hold(0.3);
  rig.command(1, {0.0, 0.0, 0.5});
  double prev = w.instrument_truth(1).jaw_a_rad;
  double fastest = 0.0;
  double reached_s = -1.0;
  for (int k = 1; k <= 600; ++k) {
    rig.hold(0.001);
    const double q = w.instrument_truth(1).jaw_a_rad;
    fastest = std::max(fastest, std::abs(q - prev) / 0.001);
    prev = q;
    if (reached_s < 0.0 && std::abs(q - 0.5) < 0.01) reached_s = k * 1e-3;
  }
  std::printf("jaw: top speed %.2f rad/s (drive limit %.2f), 0 -> 0.5 rad within 0.01 in %.3f s\n",
              fastest, top_speed, reached_s);
  EXPECT_LE(fastest, 1.05 * top_speed);
  EXPECT_GE(fastest, 0.7 * top_speed);
  ASSERT_GT(reached_s, 0.0);
  EXPECT_LT(reached_s, 0.5 / top_speed + 0.25);
  EXPECT_NEAR(w.instrument_truth(1).jaw_b_rad, 0.5, 0.01);
}

// Closed jaws hold a piece by contact friction: it is lifted 3 cm and carried, slipping less than
// half a millimetre in the jaws over 2 s; the jaws opening drop it back onto the board.
TEST(PracticeScene, ClosedJawsHoldAPieceByFrictionAndOpeningDropsIt) {
  PracticeRig rig;
  auto& w = rig.world();
  const double z0 = w.piece(0).p_S.z();
  grasp_piece(rig, 0, 0);
  InstrumentTruth it = w.instrument_truth(0);
  EXPECT_EQ(it.held_piece, 0);
  EXPECT_GT(it.pinch_force_n, 1.0);
  const Vec3 g = rig.grip_S(0);
  rig.move_grip(0, g + Vec3(0, 0, 0.03), 0.02, 2.5);
  const Vec3 rel0 = w.piece(0).p_S - rig.grip_S(0);
  rig.move_grip(0, rig.grip_S(0) + Vec3(0.02, 0.02, 0), 0.02, 2.0);
  const Vec3 rel1 = w.piece(0).p_S - rig.grip_S(0);
  it = w.instrument_truth(0);
  const double lifted = w.piece(0).p_S.z() - z0;
  std::printf("held: lifted %.1f mm, slip in the jaws over the carry %.3f mm, pinch %.2f N\n",
              lifted * 1e3, (rel1 - rel0).norm() * 1e3, it.pinch_force_n);
  EXPECT_GT(lifted, 0.025);
  EXPECT_LT((rel1 - rel0).norm(), 5e-4);
  EXPECT_EQ(it.held_piece, 0);

  rig.command(0, rig.pointing(0, Vec3(0, 0, -1), 0.5));
  rig.hold(0.4);
  const PieceTruth p = w.piece(0);
  std::printf("opened: piece at %.1f mm above its start, held %d\n", (p.p_S.z() - z0) * 1e3,
              w.instrument_truth(0).held_piece);
  EXPECT_EQ(w.instrument_truth(0).held_piece, -1);
  EXPECT_LT(p.p_S.z() - z0, 0.002);  // back on the board
}

// The grip is friction, not a weld: blades as slippery as μ 0.2 (below tan of the faces' ≈ 0.35
// rad tilt on the piece) squeeze it out instead of lifting it.
TEST(PracticeScene, SlipperyBladesDoNotLiftThePiece) {
  FollowerWorldConfig c = practice_config();
  c.practice.instrument.jaw_friction = 0.2;
  c.practice.objects.friction = 0.2;
  PracticeRig rig(c);
  auto& w = rig.world();
  const double z0 = w.piece(0).p_S.z();
  grasp_piece(rig, 0, 0);
  rig.move_grip(0, rig.grip_S(0) + Vec3(0, 0, 0.03), 0.02, 2.5);
  const double lifted = w.piece(0).p_S.z() - z0;
  std::printf("slippery: piece %.1f mm above its start after a 30 mm lift\n", lifted * 1e3);
  EXPECT_LT(lifted, 0.01);
}

// The sac is soft: pressing it with the closed jaws indents it, the pressed element following the
// blades, with a force that grows with the depth (frictionless wet tissue: with friction and the
// noslip pass the blades locked between elements, which slide only radially).
TEST(PracticeScene, PressingTheSacIndentsItWithAForceGrowingWithDepth) {
  PracticeRig rig;
  auto& w = rig.world();
  rig.hold(1.0);  // the sac settles under its weight
  int e_top = 0;
  for (int i = 0; i < w.tissue().elements; ++i) {
    if (w.tissue_element_S(i).z() > w.tissue_element_S(e_top).z()) e_top = i;
  }
  const Vec3 top = w.tissue_element_S(e_top);  // on the outer surface (the sphere is inset)
  const Vec3 settled = top;
  rig.command(1, rig.pointing(1, Vec3(0, 0, -1), 0.0));
  // The blade tips (8 mm past the grip point) 4 mm above the top.
  rig.move_grip(1, top + Vec3(0, 0, 0.012), 0.05, 3.0);
  const double f_above = w.instrument_truth(1).tissue_force_n;
  std::vector<double> force, moved;
  for (double depth : {0.002, 0.004, 0.006}) {
    rig.move_grip(1, top + Vec3(0, 0, 0.008 - depth), 0.01, 1.5);
    force.push_back(w.instrument_truth(1).tissue_force_n);
    moved.push_back(settled.z() - w.tissue_element_S(e_top).z());
    std::printf("sac: pressed %.0f mm: force %.2f N, the element pushed in %.1f mm\n", depth * 1e3,
                force.back(), moved.back() * 1e3);
  }
  EXPECT_LT(f_above, 0.05);
  EXPECT_GT(force[0], 0.1);
  EXPECT_GT(force[1], force[0]);
  EXPECT_GT(force[2], force[1]);
  EXPECT_LT(force[2], 10.0);  // soft: the 3-N threshold is a few mm in, not a wall
  EXPECT_GT(moved[0], 0.001);
  EXPECT_GT(moved[2], moved[1]);
  EXPECT_GT(moved[1], moved[0]);
}

// The 1-kHz path of the practice scene: step with a held piece, the instrument command and every
// practice query, without an allocation.
TEST(PracticeScene, StepCommandsAndQueriesAllocateNothing) {
  PracticeRig rig;
  auto& w = rig.world();
  grasp_piece(rig, 0, 0);
  double sink = 0.0;
  {
    openmaster::test::AllocGuard guard;
    for (int k = 0; k < 50; ++k) {
      InstrumentCommand c;
      c.jaw_rad = 0.0;
      c.wrist_pitch_rad = 1e-3 * k;
      w.set_instrument_command(1, c);
      const bool ok = w.step(0.001);
      const InstrumentTruth it = w.instrument_truth(0);
      const PieceTruth p = w.piece(0);
      const TissueTruth t = w.tissue();
      sink += it.pinch_force_n + p.p_S.z() + t.max_displacement_m + w.tissue_element_S(0).z() +
              (ok ? 1.0 : 0.0);
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_GT(sink, 0.0);
}

// Through the patient side's own path: a master-state stream into a FollowerArm (adapter, RCM
// controller) on the practice scene's simulated FR3. The grasp closes the jaws and the console
// wrist's angles turn the instrument's wrist, each within its rate limits.
TEST(PracticeScene, TheAdapterDrivesTheJawsFromTheGraspAndTheWristFromTheConsoleWrist) {
  FollowerWorld world(practice_config());
  follower::FollowerConfig base;
  const follower::FollowerConfig cfg = follower_config_for(base, world);
  follower::FollowerArm arm(link::Side::kRight, cfg, world.robot(0));
  ASSERT_TRUE(arm.start(0));
  uint32_t seq = 0;
  const auto& ic = world.config().practice.instrument;
  double jaw_fastest = 0.0, prev_jaw = 0.0;
  for (int k = 0; k < 4000; ++k) {
    const int64_t now = static_cast<int64_t>(k) * 1'000'000;
    if (k % 5 == 0) {
      link::MasterState s;
      s.stamp_ns = now;
      s.seq = ++seq;
      s.clutch = k < 100 ? 0 : 1;
      s.flags = link::master_flags::kAll;
      s.position_W_m = {0.0, 0.0, 0.0};
      s.grasp = k < 1000 ? 0.0 : k < 2500 ? 1.0 : 0.0;  // open, closed, open again
      s.wrist_rad = {k < 1000 ? 0.0 : 0.4, k < 1000 ? 0.0 : -0.3};
      arm.on_master_state(s, now);
    }
    ASSERT_TRUE(arm.step(now));
    ASSERT_TRUE(world.step(0.001));
    const InstrumentTruth it = world.instrument_truth(0);
    jaw_fastest = std::max(jaw_fastest, std::abs(it.jaw_a_rad - prev_jaw) / 0.001);
    prev_jaw = it.jaw_a_rad;
    if (k == 999) {
      // Engaged with the grasp open: the jaws are open (jaw 0 → jaw_open_max_rad).
      EXPECT_NEAR(it.jaw_a_rad, ic.jaw_open_max_rad, 0.02);
      EXPECT_NEAR(it.wrist_pitch_rad, 0.0, 0.01);
    }
    if (k == 2499) {
      EXPECT_NEAR(it.jaw_a_rad, 0.0, 0.02);  // closed on nothing
      EXPECT_NEAR(it.jaw_b_rad, 0.0, 0.02);
      EXPECT_NEAR(it.wrist_pitch_rad, 0.4, 0.02);
      EXPECT_NEAR(it.wrist_yaw_rad, -0.3, 0.02);
    }
  }
  EXPECT_NEAR(world.instrument_truth(0).jaw_a_rad, ic.jaw_open_max_rad, 0.02);
  // The jaw command's rate limits (0.6/s after engaging, then 12/s of the 0.52-rad range) are
  // faster than the drive (2.5 rad/s): the drive's top speed bounds the blades.
  std::printf("adapter-driven jaw: fastest %.2f rad/s\n", jaw_fastest);
  EXPECT_LE(jaw_fastest, 1.05 * ic.jaw_tau_max_nm / ic.jaw_damping_nms);
}

// The same commands give the same scene, bit for bit.
TEST(PracticeScene, IsDeterministic) {
  std::vector<double> q[2];
  for (auto& out : q) {
    PracticeRig rig;
    grasp_piece(rig, 0, 1);
    out.resize(static_cast<std::size_t>(rig.world().position_size()));
    rig.world().copy_positions(out.data());
  }
  EXPECT_EQ(q[0], q[1]);
}

}  // namespace
}  // namespace openmaster::sim
