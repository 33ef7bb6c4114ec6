// Chain properties: analytic plants for the programmatic constructor, Jacobian against finite
// differences, folding and mass scaling of the console arm, no allocation per call, and clear
// errors on bad URDF input.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "core/se3.hpp"
#include "model/chain.hpp"
#include "model/model_config.hpp"
#include "model_test_util.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::model {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string console_xml() {
  std::ifstream in(test::console_arm_path());
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) s.replace(pos, from.size(), to);
  return s;
}

// Planar 2R arm in the x–z plane, both joints about +y, gravity along −z; link length l1, COMs
// at lc1 / lc2 along each link's x axis.
Chain planar_2r(double m1, double m2, double l1, double lc1, double lc2) {
  Joint a;
  a.name = "a";
  a.axis = Vec3::UnitY();
  a.lower = -M_PI;
  a.upper = M_PI;
  a.mass = m1;
  a.com = Vec3(lc1, 0, 0);
  a.inertia = Mat3::Identity() * 1e-3;
  Joint b = a;
  b.name = "b";
  b.X_PJ.translation() = Vec3(l1, 0, 0);
  b.mass = m2;
  b.com = Vec3(lc2, 0, 0);
  Pose tool = Pose::Identity();
  tool.translation() = Vec3(0.4, 0, 0);
  return Chain({a, b}, tool, Vec3(0, 0, -9.81));
}

TEST(Chain, PlanarTwoLinkGravityMatchesClosedForm) {
  const double m1 = 1.3, m2 = 0.7, l1 = 0.5, lc1 = 0.2, lc2 = 0.15, g = 9.81;
  const Chain chain = planar_2r(m1, m2, l1, lc1, lc2);
  Workspace ws(chain);
  VectorX tau(2);
  std::mt19937_64 rng(1);
  for (int s = 0; s < 50; ++s) {
    const VectorX q = test::random_q(chain, rng);
    gravity(chain, ws, q, tau);
    // Rotation about +y by q takes x to (cos q, 0, −sin q), so a point at distance r along the
    // link is at height −r·sin q and V = −g·Σ m·r·sin(·). Holding torque τ = ∂V/∂q.
    const double dV1 =
        -g * (m1 * lc1 * std::cos(q[0]) + m2 * (l1 * std::cos(q[0]) + lc2 * std::cos(q[0] + q[1])));
    const double dV2 = -g * m2 * lc2 * std::cos(q[0] + q[1]);
    EXPECT_NEAR(tau[0], dV1, 1e-12);
    EXPECT_NEAR(tau[1], dV2, 1e-12);
    // Tool point: planar FK.
    const Pose& X = tool_pose(chain, ws, q);
    EXPECT_NEAR(X.translation().x(), l1 * std::cos(q[0]) + 0.4 * std::cos(q[0] + q[1]), 1e-14);
    EXPECT_NEAR(X.translation().z(), -l1 * std::sin(q[0]) - 0.4 * std::sin(q[0] + q[1]), 1e-14);
  }
}

TEST(Chain, ModifiedDhMatchesItsDefinition) {
  // A 2R planar arm in modified DH (alpha = 0, axes z, link 1 along x): FK in closed form.
  const double l1 = 0.3, l2 = 0.25;
  Joint a;
  a.name = "a";
  a.lower = -M_PI;
  a.upper = M_PI;
  a.X_PJ = modified_dh(0.0, 0.1, 0.0);
  Joint b = a;
  b.name = "b";
  b.X_PJ = modified_dh(l1, 0.0, 0.0);
  Pose tool = modified_dh(l2, 0.0, 0.0);
  const Chain chain({a, b}, tool, Vec3(0, 0, -9.81));
  Workspace ws(chain);
  VectorX q(2);
  q << 0.4, -1.1;
  const Vec3 p = tool_pose(chain, ws, q).translation();
  EXPECT_NEAR(p.x(), l1 * std::cos(0.4) + l2 * std::cos(0.4 - 1.1), 1e-15);
  EXPECT_NEAR(p.y(), l1 * std::sin(0.4) + l2 * std::sin(0.4 - 1.1), 1e-15);
  EXPECT_NEAR(p.z(), 0.1, 1e-15);
  // alpha turns the next axis about the previous x; theta_offset adds to q; d moves along new z.
  const Pose X = modified_dh(0.2, 0.05, M_PI / 2, 0.3);
  EXPECT_LT((X.translation() - Vec3(0.2, -0.05, 0.0)).norm(), 1e-15);
  EXPECT_LT((X.linear() * Vec3::UnitZ() - Vec3(0, -1, 0)).norm(), 1e-15);
  EXPECT_LT((X.linear() * Vec3::UnitX() - Vec3(std::cos(0.3), 0, std::sin(0.3))).norm(), 1e-15);
}

TEST(Chain, PrismaticJointCarriesTheWeightAboveIt) {
  Joint lift;
  lift.name = "lift";
  lift.type = JointType::kPrismatic;
  lift.axis = Vec3(0, 0, 2);  // normalised by the constructor
  lift.lower = 0;
  lift.upper = 1;
  lift.mass = 2.0;
  Joint turn;
  turn.name = "turn";
  turn.axis = Vec3::UnitX();
  turn.lower = -1;
  turn.upper = 1;
  turn.mass = 0.5;
  turn.com = Vec3(0, 0.3, 0);
  const Chain chain({lift, turn}, Pose::Identity(), Vec3(0, 0, -9.81));
  EXPECT_DOUBLE_EQ(chain.joint(0).axis.norm(), 1.0);
  Workspace ws(chain);
  VectorX tau(2), q(2);
  q << 0.4, 0.3;
  gravity(chain, ws, q, tau);
  EXPECT_NEAR(tau[0], 2.5 * 9.81, 1e-12);
  // COM at 0.3·(0, cos q, sin q): holding torque about +x = m g 0.3 cos q.
  EXPECT_NEAR(tau[1], 0.5 * 9.81 * 0.3 * std::cos(0.3), 1e-12);
  EXPECT_NEAR(tool_pose(chain, ws, q).translation().z(), 0.4, 1e-15);
}

TEST(Chain, ConsoleArmLoadsWithEightJointsAndFoldsLockedGears) {
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  ASSERT_EQ(chain.dof(), 8);
  const char* names[] = {
      "joint1",         "joint2", "joint3", "joint4", "joint5", "joint6", "link_1dof_2dof_joint",
      "link_2dof_joint"};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(chain.joint_index(names[i]), i);
  EXPECT_EQ(chain.joint_index("gear_1_joint"), -1);
  EXPECT_EQ(chain.tip_link(), "link_2dof");
  EXPECT_NEAR(chain.base_mass(), 1.02, 1e-15);  // dummy_link has no inertial
  // joint6's body = link6 + link_1dof (fixed); q8's body = link_2dof + both gears.
  EXPECT_NEAR(chain.joint(5).mass, 0.007 + 0.068677, 1e-15);
  EXPECT_NEAR(chain.joint(7).mass, 0.050085 + 0.002480 + 0.002482, 1e-15);
  EXPECT_NEAR(chain.moving_mass(), 0.71 + 1.17 + 0.5 + 0.38 + 0.383 + 0.007 + 0.202998, 1e-12);
  EXPECT_NEAR(chain.joint(6).damping, 0.01, 0);
  EXPECT_NEAR(chain.joint(7).friction, 0.01, 0);
  EXPECT_EQ(chain.joint(6).axis, Vec3(-1, 0, 0));
  EXPECT_DOUBLE_EQ(chain.joint(1).lower, 0.0);
  EXPECT_DOUBLE_EQ(chain.joint(1).upper, 3.14);
  EXPECT_DOUBLE_EQ(chain.joint(5).velocity_limit, 3.0);
  // Folded inertia stays symmetric positive definite.
  for (const auto& j : chain.joints()) {
    EXPECT_LT((j.inertia - j.inertia.transpose()).norm(), 1e-18) << j.name;
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat3>(j.inertia).eigenvalues().minCoeff(), 0.0)
        << j.name;
  }
  // Every URDF link has a frame.
  for (const char* link : {"dummy_link", "base_link", "link6", "link_1dof", "link_gear_2"}) {
    EXPECT_GE(chain.frame_index(link), 0) << link;
  }
}

TEST(Chain, ToolPointIsTheWristGimbalCentre) {
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  Workspace ws(chain);
  std::mt19937_64 rng(5);
  VectorX q = test::random_q(chain, rng);
  const Vec3 p0 = tool_pose(chain, ws, q).translation();
  EXPECT_EQ(
      ws.X_BT.translation(),
      (frame_pose(chain, ws, chain.frame_index("link_2dof")) * chain.X_tip_tool()).translation());
  // Turning q8 does not move T; turning q7 moves it by at most the 1.702 mm axis offset.
  q[7] += 0.8;
  EXPECT_LT((tool_pose(chain, ws, q).translation() - p0).norm(), 1e-15);
  VectorX q1 = q;
  q1[6] = 0.0;
  const Vec3 p_q7_zero = tool_pose(chain, ws, q1).translation();
  double worst = 0.0;
  for (double dq = -1.5; dq <= 1.5; dq += 0.1) {
    VectorX q2 = q;
    q2[6] = dq;
    worst = std::max(worst, (tool_pose(chain, ws, q2).translation() - p_q7_zero).norm());
  }
  EXPECT_GT(worst, 1e-4);
  EXPECT_LE(worst, 2 * 0.001702 + 1e-12);
}

TEST(Chain, JacobianMatchesCentralDifferences) {
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  Workspace ws(chain);
  Jacobian J(6, chain.dof());
  std::mt19937_64 rng(11);
  const double h = 1e-6;
  double worst = 0.0;
  for (int s = 0; s < 50; ++s) {
    const VectorX q = test::random_q(chain, rng);
    tool_jacobian(chain, ws, q, J);
    for (int i = 0; i < chain.dof(); ++i) {
      VectorX qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Pose Xp = tool_pose(chain, ws, qp);
      const Pose Xm = tool_pose(chain, ws, qm);
      const Vec3 v = (Xp.translation() - Xm.translation()) / (2 * h);
      const Vec3 w = core::log_so3(Xp.linear() * Xm.linear().transpose()) / (2 * h);
      worst = std::max(worst, (J.block<3, 1>(0, i) - v).cwiseAbs().maxCoeff());
      worst = std::max(worst, (J.block<3, 1>(3, i) - w).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-8);
}

TEST(Chain, GravityIsTheGradientOfPotentialEnergy) {
  // τ_hold = ∂V/∂q with V = −Σ m_i g·c_i: checks RNEA against an energy argument.
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  Workspace ws(chain);
  auto potential = [&](const VectorX& q) {
    forward_kinematics(chain, ws, q);
    double V = 0.0;
    for (int i = 0; i < chain.dof(); ++i) {
      V -= chain.joint(i).mass *
           chain.gravity_B().dot(ws.X_BJ[static_cast<std::size_t>(i)] * chain.joint(i).com);
    }
    return V;
  };
  std::mt19937_64 rng(13);
  VectorX tau(chain.dof());
  for (int s = 0; s < 20; ++s) {
    const VectorX q = test::random_q(chain, rng);
    gravity(chain, ws, q, tau);
    for (int i = 0; i < chain.dof(); ++i) {
      VectorX qp = q, qm = q;
      qp[i] += 1e-6;
      qm[i] -= 1e-6;
      EXPECT_NEAR(tau[i], (potential(qp) - potential(qm)) / 2e-6, 1e-7) << i;
    }
  }
}

TEST(Chain, ModuleMassScaleScalesTheModuleOnly) {
  auto options = test::console_arm_options();
  const Chain nominal = Chain::from_urdf_file(test::console_arm_path(), options);
  options.mass_scale = 207.0 / 203.0;
  const Chain scaled = Chain::from_urdf_file(test::console_arm_path(), options);
  const double module = 0.202998;
  EXPECT_NEAR(scaled.moving_mass() - nominal.moving_mass(), module * (options.mass_scale - 1.0),
              1e-14);
  EXPECT_NEAR(scaled.base_mass(), nominal.base_mass(), 0.0);
  // Only the module is beyond q7: its torques scale exactly; the COM is unchanged.
  auto options2 = options;
  options2.mass_scale = 2.0;
  const Chain doubled = Chain::from_urdf_file(test::console_arm_path(), options2);
  Workspace wn(nominal), ws(scaled), wd(doubled);
  VectorX tn(8), ts(8), td(8);
  std::mt19937_64 rng(17);
  for (int s = 0; s < 20; ++s) {
    const VectorX q = test::random_q(nominal, rng);
    gravity(nominal, wn, q, tn);
    gravity(scaled, ws, q, ts);
    EXPECT_NEAR(ts[6], options.mass_scale * tn[6], 1e-14);
    EXPECT_NEAR(ts[7], options.mass_scale * tn[7], 1e-14);
    // τ is affine in the scale: τ(s) − τ(1) = (s − 1)·(τ(2) − τ(1)) on every joint.
    gravity(doubled, wd, q, td);
    EXPECT_LT(((ts - tn) - (options.mass_scale - 1.0) * (td - tn)).cwiseAbs().maxCoeff(), 1e-13);
    EXPECT_GT((td - tn).cwiseAbs().maxCoeff(), 0.1);
  }
  EXPECT_EQ(scaled.joint(7).com, nominal.joint(7).com);
}

TEST(Chain, AlgorithmsAllocateNothing) {
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  Workspace ws(chain);
  VectorX tau(chain.dof());
  Jacobian J(6, chain.dof());
  Eigen::Matrix<double, 8, 1> q8;
  q8 << 0.1, 1.0, -1.2, 0.3, -0.4, 0.5, 0.2, -0.3;
  const VectorX q = q8;
  const int frame = chain.frame_index("link6");
  double sink = 0.0;
  {
    openmaster::test::AllocGuard guard;
    for (int k = 0; k < 10; ++k) {
      gravity(chain, ws, q, tau);
      gravity(chain, ws, q8, tau);  // fixed-size input through Eigen::Ref: no temporary
      forward_kinematics(chain, ws, q);
      sink += tool_pose(chain, ws, q).translation().x();
      tool_jacobian(chain, ws, q, J);
      sink += frame_pose(chain, ws, frame).translation().z();
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_TRUE(std::isfinite(sink + tau.sum() + J.sum()));
}

TEST(Chain, ProgrammaticChainReproducesTheLoadedOne) {
  const Chain loaded = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  // The loader's joints fed back through the public constructor: same algorithms, same result.
  Pose X_B_first = Pose::Identity();
  X_B_first.translation() = Vec3(0.1, -0.2, 0.3);
  std::vector<Joint> joints = loaded.joints();
  joints.front().X_PJ = core::invert(X_B_first) * joints.front().X_PJ;
  const Chain built(joints, loaded.X_last_tool(), loaded.gravity_B(), X_B_first);
  Workspace wa(loaded), wb(built);
  VectorX ta(8), tb(8);
  std::mt19937_64 rng(19);
  for (int s = 0; s < 10; ++s) {
    const VectorX q = test::random_q(loaded, rng);
    gravity(loaded, wa, q, ta);
    gravity(built, wb, q, tb);
    EXPECT_LT((ta - tb).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT(
        (tool_pose(loaded, wa, q).translation() - tool_pose(built, wb, q).translation()).norm(),
        1e-14);
  }
}

// ---------- bad input ----------

TEST(ChainErrors, MissingFileNamesThePath) {
  EXPECT_THAT([] { (void)Chain::from_urdf_file("/nonexistent/arm.urdf"); },
              ::testing::ThrowsMessage<ModelError>(HasSubstr("/nonexistent/arm.urdf")));
}

TEST(ChainErrors, MalformedXmlNamesTheSource) {
  EXPECT_THAT([] { (void)Chain::from_urdf_string("<robot name='x'><link name=", {}, "bad.urdf"); },
              ::testing::ThrowsMessage<ModelError>(HasSubstr("bad.urdf")));
}

TEST(ChainErrors, UnknownBaseTipLockedOrScaledNamesThem) {
  const std::string xml = console_xml();
  auto expect = [&](ChainOptions o, const std::string& name) {
    EXPECT_THAT(
        [&] { (void)Chain::from_urdf_string(xml, o, "arm.urdf"); },
        ::testing::ThrowsMessage<ModelError>(AllOf(HasSubstr("arm.urdf"), HasSubstr(name))));
  };
  auto o = test::console_arm_options();
  o.base_link = "no_such_base";
  expect(o, "no_such_base");
  o = test::console_arm_options();
  o.tip_link = "no_such_tip";
  expect(o, "no_such_tip");
  o = test::console_arm_options();
  o.locked_joints.push_back("gear_3_joint");
  expect(o, "gear_3_joint");
  o = test::console_arm_options();
  o.scaled_links = {"link_9dof"};
  expect(o, "link_9dof");
  o = test::console_arm_options();
  o.mass_scale = 0.0;
  expect(o, "mass_scale");
}

TEST(ChainErrors, BranchingChainNamesBothJoints) {
  auto o = test::console_arm_options();
  o.tip_link.clear();
  o.locked_joints.clear();  // both gear joints move → link_2dof branches
  EXPECT_THAT([&] { (void)Chain::from_urdf_string(console_xml(), o, "arm.urdf"); },
              ::testing::ThrowsMessage<ModelError>(
                  AllOf(HasSubstr("arm.urdf"), HasSubstr("branches"), HasSubstr("gear_1_joint"),
                        HasSubstr("gear_2_joint"))));
  o.locked_joints = {"gear_2_joint"};  // a single unlocked gear is a valid 9-joint chain
  EXPECT_EQ(Chain::from_urdf_string(console_xml(), o, "arm.urdf").dof(), 9);
}

TEST(ChainErrors, MovingJointBeyondTipIsRefused) {
  auto o = test::console_arm_options();
  o.tip_link = "link6";
  EXPECT_THAT([&] { (void)Chain::from_urdf_string(console_xml(), o, "arm.urdf"); },
              ::testing::ThrowsMessage<ModelError>(
                  AllOf(HasSubstr("link_1dof_2dof_joint"), HasSubstr("link6"))));
  // Locking the wrist makes link6 a valid tip (6 joints, wrist mass folded into link6's body).
  o.locked_joints.insert(o.locked_joints.end(), {"link_1dof_2dof_joint", "link_2dof_joint"});
  const Chain six = Chain::from_urdf_string(console_xml(), o, "arm.urdf");
  EXPECT_EQ(six.dof(), 6);
  EXPECT_NEAR(six.joint(5).mass, 0.007 + 0.202998, 1e-12);
}

TEST(ChainErrors, FloatingOrPlanarMovingJointIsRefused) {
  const std::string xml =
      replace_once(console_xml(), "<joint name=\"link6_to_link_1dof\" type=\"fixed\">",
                   "<joint name=\"link6_to_link_1dof\" type=\"floating\">");
  EXPECT_THAT([&] { (void)Chain::from_urdf_string(xml, test::console_arm_options(), "arm.urdf"); },
              ::testing::ThrowsMessage<ModelError>(AllOf(
                  HasSubstr("arm.urdf"), HasSubstr("link6_to_link_1dof"), HasSubstr("floating"))));
  // Locking it is allowed.
  auto o = test::console_arm_options();
  o.locked_joints.push_back("link6_to_link_1dof");
  EXPECT_EQ(Chain::from_urdf_string(xml, o, "arm.urdf").dof(), 8);
}

TEST(ChainErrors, ProgrammaticChainChecksItsInput) {
  EXPECT_THROW(Chain({}, Pose::Identity(), Vec3(0, 0, -9.81)), ModelError);
  Joint j;
  j.name = "zero_axis";
  j.axis = Vec3::Zero();
  EXPECT_THAT([&] { Chain({j}, Pose::Identity(), Vec3(0, 0, -9.81)); },
              ::testing::ThrowsMessage<ModelError>(HasSubstr("zero_axis")));
  j.axis = Vec3::UnitZ();
  j.name = "inverted";
  j.lower = 1.0;
  j.upper = -1.0;
  EXPECT_THAT([&] { Chain({j}, Pose::Identity(), Vec3(0, 0, -9.81)); },
              ::testing::ThrowsMessage<ModelError>(HasSubstr("inverted")));
}

}  // namespace
}  // namespace openmaster::model
