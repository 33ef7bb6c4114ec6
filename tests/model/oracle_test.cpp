// The console arm model against two independent implementations loading the same URDF:
// MuJoCo 2.2.2 (mj_loadXML reads URDF; qfrc_bias at zero velocity is g(q)) and orocos-KDL
// (a KDL::Chain built here from a separate urdfdom parse, ChainIdSolver_RNE and
// ChainFkSolverPos_recursive). 600 random configurations within the limits.

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <memory>
#include <random>
#include <vector>

#include "model/chain.hpp"
#include "model_test_util.hpp"
#include "support/kdl_console_chain.hpp"

namespace openmaster::model {
namespace {

constexpr int kSamples = 600;
constexpr double kTorqueTol = 1e-9;     // N·m
constexpr double kPositionTol = 1e-12;  // m
constexpr double kRotationTol = 1e-12;  // rotation-matrix entries

const std::vector<std::string> kMovingJoints = {
    "joint1",         "joint2", "joint3", "joint4", "joint5", "joint6", "link_1dof_2dof_joint",
    "link_2dof_joint"};

// ---------- MuJoCo ----------

struct MjDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
  void operator()(mjData* d) const { mj_deleteData(d); }
};

TEST(ModelOracle, GravityAndPoseMatchMuJoCo) {
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  ASSERT_EQ(chain.dof(), 8);
  char error[1000] = "";
  std::unique_ptr<mjModel, MjDeleter> m(
      mj_loadXML(test::console_arm_path().c_str(), nullptr, error, sizeof(error)));
  ASSERT_TRUE(m) << error;
  std::unique_ptr<mjData, MjDeleter> d(mj_makeData(m.get()));
  ASSERT_EQ(m->nq, 10);  // 8 moving + 2 gear hinges (held at 0 below)
  for (int k = 0; k < 3; ++k) ASSERT_EQ(m->opt.gravity[k], chain.gravity_B()[k]);
  // Every body of the file survives (nothing fused or dropped): world + 13 links.
  ASSERT_EQ(m->nbody, 14);

  std::vector<int> qadr, dadr;
  for (const auto& name : kMovingJoints) {
    const int id = mj_name2id(m.get(), mjOBJ_JOINT, name.c_str());
    ASSERT_GE(id, 0) << name;
    ASSERT_EQ(chain.joint_index(name), static_cast<int>(qadr.size())) << name;
    qadr.push_back(m->jnt_qposadr[id]);
    dadr.push_back(m->jnt_dofadr[id]);
  }
  const int b2dof = mj_name2id(m.get(), mjOBJ_BODY, "link_2dof");
  const int b6 = mj_name2id(m.get(), mjOBJ_BODY, "link6");
  ASSERT_GE(b2dof, 0);
  ASSERT_GE(b6, 0);
  const int f2dof = chain.frame_index("link_2dof");
  const int f6 = chain.frame_index("link6");
  ASSERT_GE(f2dof, 0);
  ASSERT_GE(f6, 0);

  Workspace ws(chain);
  VectorX tau(chain.dof());
  std::mt19937_64 rng(20261212);
  double max_tau = 0.0, max_pos = 0.0, max_rot = 0.0, max_abs_tau = 0.0;
  for (int s = 0; s < kSamples; ++s) {
    const VectorX q = test::random_q(chain, rng);
    mju_zero(d->qpos, m->nq);  // gear joints locked at 0
    mju_zero(d->qvel, m->nv);
    mju_zero(d->qacc, m->nv);
    for (int i = 0; i < chain.dof(); ++i) d->qpos[qadr[static_cast<std::size_t>(i)]] = q[i];
    mj_forward(m.get(), d.get());
    gravity(chain, ws, q, tau);
    for (int i = 0; i < chain.dof(); ++i) {
      const double ref = d->qfrc_bias[dadr[static_cast<std::size_t>(i)]];
      max_tau = std::max(max_tau, std::abs(tau[i] - ref));
      max_abs_tau = std::max(max_abs_tau, std::abs(ref));
    }
    for (const auto& [body, frame] : {std::pair{b2dof, f2dof}, std::pair{b6, f6}}) {
      const Pose X = frame_pose(chain, ws, frame);
      for (int r = 0; r < 3; ++r) {
        max_pos = std::max(max_pos, std::abs(X.translation()[r] - d->xpos[3 * body + r]));
        for (int c = 0; c < 3; ++c) {
          max_rot = std::max(max_rot, std::abs(X.linear()(r, c) - d->xmat[9 * body + 3 * r + c]));
        }
      }
    }
    // Tool point through MuJoCo's link_2dof pose.
    const Vec3 p_body(d->xpos[3 * b2dof], d->xpos[3 * b2dof + 1], d->xpos[3 * b2dof + 2]);
    Mat3 R_body;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) R_body(r, c) = d->xmat[9 * b2dof + 3 * r + c];
    const Vec3 p_tool = p_body + R_body * chain.X_tip_tool().translation();
    max_pos = std::max(max_pos, (p_tool - ws.X_BT.translation()).cwiseAbs().maxCoeff());
  }
  RecordProperty("max_torque_diff_Nm", std::to_string(max_tau));
  RecordProperty("max_position_diff_m", std::to_string(max_pos));
  std::printf(
      "MuJoCo: max |dtau| = %.3e N·m (|tau| up to %.3f), max |dp| = %.3e m, max |dR| = %.3e\n",
      max_tau, max_abs_tau, max_pos, max_rot);
  EXPECT_GT(max_abs_tau, 1.0);  // the comparison is not vacuous
  EXPECT_LT(max_tau, kTorqueTol);
  EXPECT_LT(max_pos, kPositionTol);
  EXPECT_LT(max_rot, kRotationTol);
}

// ---------- orocos-KDL ----------

using openmaster::test::kdl_console_chain;
using openmaster::test::read_text;

TEST(ModelOracle, GravityAndPoseMatchKdl) {
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), test::console_arm_options());
  const auto model = urdf::parseURDF(read_text(test::console_arm_path()));
  ASSERT_TRUE(model);
  std::vector<std::string> links;
  const KDL::Chain kchain = kdl_console_chain(*model, links);
  ASSERT_EQ(static_cast<int>(kchain.getNrOfJoints()), chain.dof());
  ASSERT_EQ(kchain.getNrOfSegments(), 11u);  // base_link … link_gear_1

  const Vec3 g = chain.gravity_B();
  KDL::ChainIdSolver_RNE id(kchain, KDL::Vector(g.x(), g.y(), g.z()));
  KDL::ChainFkSolverPos_recursive fk(kchain);
  const auto n = kchain.getNrOfJoints();
  KDL::JntArray kq(n), zero(n), ktau(n);
  KDL::Wrenches f_ext(kchain.getNrOfSegments(), KDL::Wrench::Zero());

  Workspace ws(chain);
  VectorX tau(chain.dof());
  std::mt19937_64 rng(7);
  double max_tau = 0.0, max_pos = 0.0, max_rot = 0.0;
  for (int s = 0; s < kSamples; ++s) {
    const VectorX q = test::random_q(chain, rng);
    for (unsigned i = 0; i < n; ++i) kq(i) = q[static_cast<Eigen::Index>(i)];
    ASSERT_GE(id.CartToJnt(kq, zero, zero, f_ext, ktau), 0);
    gravity(chain, ws, q, tau);
    for (unsigned i = 0; i < n; ++i) {
      max_tau = std::max(max_tau, std::abs(tau[static_cast<Eigen::Index>(i)] - ktau(i)));
    }
    // Every link frame on the path.
    for (std::size_t k = 0; k < links.size(); ++k) {
      KDL::Frame F;
      ASSERT_GE(fk.JntToCart(kq, F, static_cast<int>(k + 1)), 0);
      const int frame = chain.frame_index(links[k]);
      ASSERT_GE(frame, 0) << links[k];
      const Pose X = frame_pose(chain, ws, frame);
      for (int r = 0; r < 3; ++r) {
        max_pos = std::max(max_pos, std::abs(X.translation()[r] - F.p(r)));
        for (int c = 0; c < 3; ++c)
          max_rot = std::max(max_rot, std::abs(X.linear()(r, c) - F.M(r, c)));
      }
    }
    // Tool point.
    KDL::Frame F2;
    ASSERT_GE(fk.JntToCart(kq, F2, 10), 0);  // through link_2dof
    const Vec3& t = chain.X_tip_tool().translation();
    const KDL::Vector pT = F2 * KDL::Vector(t.x(), t.y(), t.z());
    for (int r = 0; r < 3; ++r)
      max_pos = std::max(max_pos, std::abs(ws.X_BT.translation()[r] - pT(r)));
  }
  std::printf("KDL: max |dtau| = %.3e N·m, max |dp| = %.3e m, max |dR| = %.3e\n", max_tau, max_pos,
              max_rot);
  EXPECT_LT(max_tau, kTorqueTol);
  EXPECT_LT(max_pos, kPositionTol);
  EXPECT_LT(max_rot, kRotationTol);
}

// With the measured module mass (scale 207/203) the comparison still holds when MuJoCo's module
// bodies are scaled the same way.
TEST(ModelOracle, ScaledModuleMatchesScaledMuJoCo) {
  auto options = test::console_arm_options();
  options.mass_scale = 207.0 / 203.0;
  const Chain chain = Chain::from_urdf_file(test::console_arm_path(), options);
  char error[1000] = "";
  std::unique_ptr<mjModel, MjDeleter> m(
      mj_loadXML(test::console_arm_path().c_str(), nullptr, error, sizeof(error)));
  ASSERT_TRUE(m) << error;
  for (const auto& name : options.scaled_links) {
    const int b = mj_name2id(m.get(), mjOBJ_BODY, name.c_str());
    ASSERT_GE(b, 0) << name;
    m->body_mass[b] *= options.mass_scale;
    for (int k = 0; k < 3; ++k) m->body_inertia[3 * b + k] *= options.mass_scale;
  }
  std::unique_ptr<mjData, MjDeleter> d(mj_makeData(m.get()));
  Workspace ws(chain);
  VectorX tau(chain.dof());
  std::mt19937_64 rng(3);
  double max_tau = 0.0;
  for (int s = 0; s < 100; ++s) {
    const VectorX q = test::random_q(chain, rng);
    mju_zero(d->qpos, m->nq);
    for (int i = 0; i < chain.dof(); ++i) {
      const int id =
          mj_name2id(m.get(), mjOBJ_JOINT, kMovingJoints[static_cast<std::size_t>(i)].c_str());
      d->qpos[m->jnt_qposadr[id]] = q[i];
    }
    mj_forward(m.get(), d.get());
    gravity(chain, ws, q, tau);
    for (int i = 0; i < chain.dof(); ++i) {
      const int id =
          mj_name2id(m.get(), mjOBJ_JOINT, kMovingJoints[static_cast<std::size_t>(i)].c_str());
      max_tau = std::max(max_tau, std::abs(tau[i] - d->qfrc_bias[m->jnt_dofadr[id]]));
    }
  }
  EXPECT_LT(max_tau, kTorqueTol);
}

}  // namespace
}  // namespace openmaster::model
