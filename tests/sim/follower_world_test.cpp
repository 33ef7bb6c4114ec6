// Tests of the simulated dual-FR3 follower: MJCF chain vs an independent modified-DH computation,
// servo hold under gravity, joint tracking, trocar physics (RCM, port force), phantom contact,
// command limits, determinism, zero allocation per step.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/config.hpp"
#include "sim/follower_world.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Jac5 = Eigen::Matrix<double, 5, 7>;

// --- Independent FR3 modified-DH (Craig) kinematics, follower.md §1.1 -------------------------
struct DhRow {
  double a, d, alpha;
};
constexpr std::array<DhRow, 7> kDh = {{{0.0, 0.333, 0.0},
                                       {0.0, 0.0, -kPi / 2},
                                       {0.0, 0.316, kPi / 2},
                                       {0.0825, 0.0, kPi / 2},
                                       {-0.0825, 0.384, -kPi / 2},
                                       {0.0, 0.0, kPi / 2},
                                       {0.088, 0.0, kPi / 2}}};

Mat4 rot_x(double t) {
  Mat4 T = Mat4::Identity();
  T(1, 1) = std::cos(t);
  T(1, 2) = -std::sin(t);
  T(2, 1) = std::sin(t);
  T(2, 2) = std::cos(t);
  return T;
}
Mat4 rot_z(double t) {
  Mat4 T = Mat4::Identity();
  T(0, 0) = std::cos(t);
  T(0, 1) = -std::sin(t);
  T(1, 0) = std::sin(t);
  T(1, 1) = std::cos(t);
  return T;
}
Mat4 trans(double x, double y, double z) {
  Mat4 T = Mat4::Identity();
  T(0, 3) = x;
  T(1, 3) = y;
  T(2, 3) = z;
  return T;
}

// Joint frames T_0i (i = 1..7, each on its joint axis) and the flange T_0E.
struct DhFk {
  std::array<Mat4, 7> joint;
  Mat4 flange;
};
DhFk dh_fk(const Fr3Vector& q) {
  DhFk out;
  Mat4 T = Mat4::Identity();
  for (int i = 0; i < 7; ++i) {
    const auto& r = kDh[static_cast<std::size_t>(i)];
    T = T * rot_x(r.alpha) * trans(r.a, 0, 0) * rot_z(q[i]) * trans(0, 0, r.d);
    out.joint[static_cast<std::size_t>(i)] = T;
  }
  out.flange = T * trans(0, 0, 0.107);
  return out;
}

// Position (3) + shaft-direction (2, about the flange x/y axes) task Jacobian and error.
void task(const Fr3Vector& q, const Eigen::Vector3d& p_target, const Eigen::Vector3d& u_target,
          Jac5& J, Eigen::Matrix<double, 5, 1>& e) {
  const DhFk fk = dh_fk(q);
  const Eigen::Vector3d p = fk.flange.block<3, 1>(0, 3);
  const Mat3 R = fk.flange.block<3, 3>(0, 0);
  for (int i = 0; i < 7; ++i) {
    const Mat4& Ti = fk.joint[static_cast<std::size_t>(i)];
    const Eigen::Vector3d z = Ti.block<3, 1>(0, 2);
    const Eigen::Vector3d o = Ti.block<3, 1>(0, 3);
    J.block<3, 1>(0, i) = z.cross(p - o);
    J(3, i) = R.col(0).dot(z);
    J(4, i) = R.col(1).dot(z);
  }
  const Eigen::Vector3d zf = R.col(2);
  const Eigen::Vector3d axis = zf.cross(u_target);
  const double s = axis.norm();
  const Eigen::Vector3d er = s > 1e-15
                                 ? Eigen::Vector3d(axis * (std::atan2(s, zf.dot(u_target)) / s))
                                 : Eigen::Vector3d::Zero();
  e.head<3>() = p_target - p;
  e(3) = R.col(0).dot(er);
  e(4) = R.col(1).dot(er);
}

// Minimum-norm Newton steps from q towards a flange position + shaft direction.
Fr3Vector solve_flange(Fr3Vector q, const Eigen::Vector3d& p_target,
                       const Eigen::Vector3d& u_target, int iterations = 4) {
  Jac5 J;
  Eigen::Matrix<double, 5, 1> e;
  for (int it = 0; it < iterations; ++it) {
    task(q, p_target, u_target, J, e);
    const Eigen::Matrix<double, 5, 5> A =
        J * J.transpose() + 1e-12 * Eigen::Matrix<double, 5, 5>::Identity();
    q += J.transpose() * A.ldlt().solve(e);
  }
  return q;
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(
      std::clamp(p * static_cast<double>(v.size() - 1), 0.0, static_cast<double>(v.size() - 1)));
  return v[i];
}

// --- Scene and kinematics -----------------------------------------------------------------------

TEST(FollowerWorld, SceneLoadsWithTwoArmsTrocarsAndStartPoseOnThePort) {
  FollowerWorld world;
  // 2 × (7 arm hinges + ball (4) + slide) positions.
  EXPECT_EQ(world.position_size(), 2 * (7 + 4 + 1));
  EXPECT_EQ(world.time_ns(), 0);
  EXPECT_DOUBLE_EQ(world.timestep_s(), 0.001);
  for (int a = 0; a < FollowerWorld::kArms; ++a) {
    const FollowerTruth t = world.truth(a);
    const auto& ac = world.config().arms[static_cast<std::size_t>(a)];
    EXPECT_LT(t.rcm_deviation_m, 1e-9) << "arm " << a;
    EXPECT_NEAR(t.insertion_depth_m, ac.insertion_depth_m, 1e-9);
    // The shaft starts along the configured port axis (given in S).
    const Vec3 u_S = world.X_SF(a).linear() * t.shaft_axis_F;
    const Vec3 axis = Vec3(ac.port_axis[0], ac.port_axis[1], ac.port_axis[2]).normalized();
    EXPECT_NEAR(u_S.dot(axis), 1.0, 1e-12);
    // Trocar given in S shows up in F.
    const Vec3 p_SP = world.X_SF(a) * t.p_FP;
    EXPECT_NEAR(
        (p_SP - Vec3(ac.trocar_position_m[0], ac.trocar_position_m[1], ac.trocar_position_m[2]))
            .norm(),
        0.0, 1e-12);
    // Start posture within the conservative limits.
    for (int j = 0; j < 7; ++j) {
      EXPECT_GT(world.start_q(a)[j], fr3::kQMin[static_cast<std::size_t>(j)]);
      EXPECT_LT(world.start_q(a)[j], fr3::kQMax[static_cast<std::size_t>(j)]);
    }
    std::cout << "arm " << a << " start q [rad]: " << world.start_q(a).transpose()
              << "\n  trocar in F [m]: " << t.p_FP.transpose()
              << "  tip in F [m]: " << t.p_FI.transpose() << "\n";
  }
}

TEST(FollowerWorld, FlangeAndTipMatchModifiedDhTo1e9) {
  FollowerWorldConfig cfg;
  cfg.instrument.shaft_length_m = 0.4;
  FollowerWorld world(cfg);
  // Check value from the FCI table: q = 0 puts the flange at (0.088, 0, 0.926), R = diag(1,-1,-1).
  world.set_joint_positions(0, Fr3Vector::Zero());
  const FollowerTruth t0 = world.truth(0);
  EXPECT_NEAR((t0.X_FE.translation() - Vec3(0.088, 0.0, 0.926)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((t0.X_FE.linear() - Vec3(1, -1, -1).asDiagonal().toDenseMatrix()).norm(), 0.0, 1e-12);

  std::mt19937 rng(7);
  double worst_p = 0.0;
  double worst_r = 0.0;
  for (int n = 0; n < 300; ++n) {
    Fr3Vector q;
    for (int j = 0; j < 7; ++j) {
      std::uniform_real_distribution<double> dist(fr3::kQMin[static_cast<std::size_t>(j)],
                                                  fr3::kQMax[static_cast<std::size_t>(j)]);
      q[j] = dist(rng);
    }
    const int arm = n % 2;
    world.set_joint_positions(arm, q);
    const FollowerTruth t = world.truth(arm);
    const Mat4 T = dh_fk(q).flange;
    const Vec3 p_tip = T.block<3, 3>(0, 0) * Vec3(0, 0, 0.4) + T.block<3, 1>(0, 3);
    worst_p = std::max(worst_p, (t.X_FE.translation() - T.block<3, 1>(0, 3)).norm());
    worst_p = std::max(worst_p, (t.p_FI - p_tip).norm());
    worst_r = std::max(worst_r, (t.X_FE.linear() - T.block<3, 3>(0, 0)).norm());
    EXPECT_NEAR((t.shaft_axis_F - T.block<3, 1>(0, 2)).norm(), 0.0, 1e-9);
  }
  EXPECT_LT(worst_p, 1e-9);
  EXPECT_LT(worst_r, 1e-9);
  std::cout << "MJCF vs DH over 300 poses: position " << worst_p << " m, rotation " << worst_r
            << "\n";
}

TEST(FollowerWorld, CheckedInSceneFileIsTheGeneratedSceneAndLoads) {
  FollowerWorld world;
  const std::string xml = world.scene_xml(true);
  // Compares only: the golden file is written by the separate tool write_follower_scene
  // (tests/sim/tools/, docs/testing.md), never by a test run.
  const std::string path = std::string(OPENMASTER_SOURCE_DIR) + "/models/follower_scene.xml";
  std::ifstream in(path);
  ASSERT_TRUE(in.good()) << path << " missing; regenerate it with the write_follower_scene tool";
  std::stringstream ss;
  ss << in.rdbuf();
  // Text identical except the keyframe numbers (IK output; compared numerically below).
  std::string text = ss.str();
  const auto k0 = text.find("<keyframe>");
  const auto k1 = text.find("</keyframe>\n");
  ASSERT_NE(k0, std::string::npos);
  ASSERT_NE(k1, std::string::npos);
  text.erase(k0, k1 + std::strlen("</keyframe>\n") - k0);
  EXPECT_EQ(text, world.scene_xml(false))
      << "models/follower_scene.xml is stale; regenerate it with "
         "<build>/tests/sim/write_follower_scene and review the diff";
  // MuJoCo loads the file itself and its "start" keyframe is the reset state.
  std::array<char, 1000> err{};
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err.data(), static_cast<int>(err.size()));
  ASSERT_NE(m, nullptr) << err.data();
  mjData* d = mj_makeData(m);
  mj_resetDataKeyframe(m, d, 0);
  std::vector<double> q_world(static_cast<std::size_t>(world.position_size()));
  world.copy_positions(q_world.data());
  ASSERT_EQ(m->nq, world.position_size());
  for (int i = 0; i < m->nq; ++i)
    EXPECT_NEAR(d->qpos[i], q_world[static_cast<std::size_t>(i)], 1e-12);
  EXPECT_EQ(m->nu, 14);
  EXPECT_EQ(m->neq, 2);
  mj_deleteData(d);
  mj_deleteModel(m);
}

// The scene lists its contact pairs (collision="predefined": no broadphase over every body each
// step). They must be exactly the geom pairs MuJoCo's contype/conaffinity filter admits, with the
// contact parameters a dynamic contact of the two geoms would have mixed: the same contacts as
// without the list.
TEST(FollowerWorld, ContactPairsAreTheOnesTheGeomFilterAdmitsWithTheMixedParameters) {
  FollowerWorld world;
  const std::string path = ::testing::TempDir() + "follower_scene_pairs.xml";
  {
    std::ofstream out(path);
    out << world.scene_xml(false);
  }
  std::array<char, 1000> err{};
  mjModel* m = mj_loadXML(path.c_str(), nullptr, err.data(), static_cast<int>(err.size()));
  std::remove(path.c_str());
  ASSERT_NE(m, nullptr) << err.data();
  EXPECT_EQ(m->opt.collision, mjCOL_PAIR);
  std::vector<std::pair<int, int>> admitted, listed;
  for (int g1 = 0; g1 < m->ngeom; ++g1) {
    for (int g2 = g1 + 1; g2 < m->ngeom; ++g2) {
      if (m->body_weldid[m->geom_bodyid[g1]] == m->body_weldid[m->geom_bodyid[g2]]) continue;
      if ((m->geom_contype[g1] & m->geom_conaffinity[g2]) == 0 &&
          (m->geom_contype[g2] & m->geom_conaffinity[g1]) == 0) {
        continue;
      }
      admitted.emplace_back(g1, g2);
    }
  }
  for (int p = 0; p < m->npair; ++p) {
    const int g1 = m->pair_geom1[p], g2 = m->pair_geom2[p];
    EXPECT_LT(g1, g2) << "pair " << p << ": geom1 first, as in a dynamic contact";
    listed.emplace_back(std::min(g1, g2), std::max(g1, g2));
    // MuJoCo's mixing for geoms of equal priority and solmix: the larger condim, friction,
    // margin and gap; solref and solimp averaged.
    EXPECT_EQ(m->pair_dim[p], std::max(m->geom_condim[g1], m->geom_condim[g2])) << p;
    const double f[3] = {std::max(m->geom_friction[3 * g1], m->geom_friction[3 * g2]),
                         std::max(m->geom_friction[3 * g1 + 1], m->geom_friction[3 * g2 + 1]),
                         std::max(m->geom_friction[3 * g1 + 2], m->geom_friction[3 * g2 + 2])};
    const double want_friction[5] = {f[0], f[0], f[1], f[2], f[2]};
    for (int k = 0; k < 5; ++k) EXPECT_EQ(m->pair_friction[5 * p + k], want_friction[k]) << p;
    for (int k = 0; k < mjNREF; ++k) {
      EXPECT_EQ(m->pair_solref[mjNREF * p + k],
                0.5 * (m->geom_solref[mjNREF * g1 + k] + m->geom_solref[mjNREF * g2 + k]))
          << p;
    }
    for (int k = 0; k < mjNIMP; ++k) {
      EXPECT_EQ(m->pair_solimp[mjNIMP * p + k],
                0.5 * (m->geom_solimp[mjNIMP * g1 + k] + m->geom_solimp[mjNIMP * g2 + k]))
          << p;
    }
    EXPECT_EQ(m->pair_margin[p], std::max(m->geom_margin[g1], m->geom_margin[g2])) << p;
    EXPECT_EQ(m->pair_gap[p], std::max(m->geom_gap[g1], m->geom_gap[g2])) << p;
  }
  std::sort(listed.begin(), listed.end());
  EXPECT_EQ(listed, admitted);
  EXPECT_EQ(admitted.size(), 5u);  // each shaft with the table, the phantom and the other shaft
  mj_deleteModel(m);
}

TEST(FollowerWorld, ConfigFromYamlChangesShaftLengthAndRejectsUnknownKeys) {
  FollowerWorldConfig cfg;
  core::apply_yaml(cfg, "instrument: {shaft_length_m: 0.42}\ntimestep_s: 0.0005\n", "test.yaml");
  FollowerWorld world(cfg);
  EXPECT_DOUBLE_EQ(world.timestep_s(), 0.0005);
  for (int a = 0; a < 2; ++a) {
    const FollowerTruth t = world.truth(a);
    EXPECT_NEAR((t.p_FI - t.X_FE.translation()).norm(), 0.42, 1e-12);
    EXPECT_LT(t.rcm_deviation_m, 1e-9);
  }
  FollowerWorldConfig bad;
  EXPECT_THROW(core::apply_yaml(bad, "instrument: {shaft_lenght_m: 0.4}\n", "bad.yaml"),
               core::ConfigError);
  bad.instrument.shaft_length_m = -1.0;
  EXPECT_THROW(FollowerWorld{bad}, std::runtime_error);
  FollowerWorldConfig far;
  far.arms[0].trocar_position_m = {0.0, -0.1, 2.5};  // out of reach
  EXPECT_THROW(FollowerWorld{far}, std::runtime_error);
}

// The integrator and solver are configuration: Euler at tolerance 1e-6 (the default) follows a
// joint motion like the implicit integrator at 1e-10 to within micrometres at the tip and keeps
// the trocar as tight; unknown names are refused naming the key.
TEST(FollowerWorld, PhysicsOptionsAgreeAndBadOnesAreRefused) {
  const auto run = [](const PhysicsConfig& physics, double& rcm_max_m) {
    FollowerWorldConfig cfg;
    cfg.physics = physics;
    FollowerWorld world(cfg);
    rcm_max_m = 0.0;
    for (int k = 0; k < 1500; ++k) {
      for (int a = 0; a < FollowerWorld::kArms; ++a) {
        Fr3Vector q = world.start_q(a);
        q[6] += 0.4 * std::sin(2e-3 * k);  // roll about the shaft: RCM-consistent
        Fr3Vector qd = Fr3Vector::Zero();
        qd[6] = 0.8 * std::cos(2e-3 * k);
        EXPECT_TRUE(world.robot(a).write(q, qd));
      }
      EXPECT_TRUE(world.step(0.001));
      rcm_max_m = std::max(rcm_max_m, world.rcm_deviation_m(0));
    }
    return world.truth(0);
  };
  double rcm_euler = 0.0;
  double rcm_implicit = 0.0;
  const FollowerTruth euler = run(PhysicsConfig{}, rcm_euler);
  PhysicsConfig old;
  old.integrator = "implicit";
  old.tolerance = 1e-10;
  const FollowerTruth implicit = run(old, rcm_implicit);
  EXPECT_EQ(PhysicsConfig{}.integrator, "euler");
  EXPECT_LT((euler.p_FI - implicit.p_FI).norm(), 5e-6);
  EXPECT_LT((euler.X_FE.translation() - implicit.X_FE.translation()).norm(), 5e-6);
  EXPECT_LT(rcm_euler, 1e-4);
  EXPECT_NEAR(rcm_euler, rcm_implicit, 0.05 * rcm_implicit + 1e-7);

  for (const char* yaml : {"physics: {integrator: rk4}\n", "physics: {solver: newton}\n",
                           "physics: {iterations: 0}\n", "physics: {tolerance: -1}\n"}) {
    FollowerWorldConfig bad;
    core::apply_yaml(bad, yaml, "bad.yaml");
    try {
      FollowerWorld world(bad);
      ADD_FAILURE() << yaml << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("physics."), std::string::npos) << e.what();
    }
  }
}

// --- Servo
// ----------------------------------------------------------------------------------------

double hold_sag(bool compensate) {
  FollowerWorldConfig cfg;
  cfg.servo.bias_compensation = compensate;
  cfg.trocar.enabled = false;  // the arm alone against gravity
  FollowerWorld world(cfg);
  double worst = 0.0;
  follower::FollowerFeedback fb;
  for (int k = 0; k < 1500; ++k) {
    EXPECT_TRUE(world.step(0.001));
    for (int a = 0; a < 2; ++a) {
      EXPECT_TRUE(world.robot(a).read(fb));
      EXPECT_FALSE(fb.fault);
      worst = std::max(worst, (fb.q_rad - world.start_q(a)).cwiseAbs().maxCoeff());
    }
  }
  return worst;
}

TEST(FollowerWorld, HeldConfigurationStaysPutUnderGravity) {
  const double with = hold_sag(true);
  const double without = hold_sag(false);
  std::cout << "hold 1.5 s: max joint deviation " << with << " rad with bias compensation, "
            << without << " rad without\n";
  EXPECT_LT(with, 2e-4);
  EXPECT_GT(without, 3.0 * with);  // the compensation is what holds it
}

TEST(FollowerWorld, TracksAJointTrajectoryCrisply) {
  FollowerWorldConfig cfg;
  cfg.trocar.enabled = false;
  cfg.scene.contacts = false;
  FollowerWorld world(cfg);
  const double amp = 0.15;
  const double w = 2.0 * kPi * 0.5;
  double worst = 0.0;
  double sum2 = 0.0;
  int n = 0;
  follower::FollowerFeedback fb;
  for (int k = 1; k <= 2000; ++k) {
    const double t = k * 0.001;
    const double ramp = std::min(1.0, t);  // amplitude ramp avoids a velocity step
    for (int a = 0; a < 2; ++a) {
      Fr3Vector q = world.start_q(a);
      Fr3Vector qd = Fr3Vector::Zero();
      for (int j = 0; j < 7; ++j) {
        const double s = (j % 2 == 0) ? 1.0 : -1.0;
        q[j] += s * amp * ramp * std::sin(w * t);
        qd[j] = s * amp * (ramp * w * std::cos(w * t) + (t < 1.0 ? std::sin(w * t) : 0.0));
      }
      ASSERT_TRUE(world.robot(a).write(q, qd));
    }
    ASSERT_TRUE(world.step(0.001));
    for (int a = 0; a < 2; ++a) {
      ASSERT_TRUE(world.robot(a).read(fb));
      // Compare against the command that was active during the step just taken.
      Fr3Vector q = world.start_q(a);
      for (int j = 0; j < 7; ++j) {
        q[j] += ((j % 2 == 0) ? 1.0 : -1.0) * amp * std::min(1.0, t) * std::sin(w * t);
      }
      const double e = (fb.q_rad - q).cwiseAbs().maxCoeff();
      worst = std::max(worst, e);
      sum2 += e * e;
      ++n;
    }
  }
  const double rms = std::sqrt(sum2 / n);
  std::cout << "joint tracking (0.15 rad, 0.5 Hz, all joints): max " << worst << " rad, rms " << rms
            << " rad\n";
  EXPECT_LT(worst, 3e-3);
  EXPECT_LT(rms, 1.5e-3);
}

// --- Trocar
// ---------------------------------------------------------------------------------------

struct RcmFigures {
  double rcm_max = 0.0, rcm_p99 = 0.0, force_max = 0.0, tip_err_mean = 0.0, cmd_rcm_max = 0.0;
};

// Tip on a 3 cm circle about the start tip (plane ⟂ to the port axis) with ±1 cm depth, pivoting
// about the trocar; joint commands from exact IK onto the RCM-consistent flange pose.
RcmFigures run_rcm_circle(FollowerWorld& world, double seconds) {
  RcmFigures f;
  std::vector<double> dev;
  std::array<Fr3Vector, 2> q_prev{world.start_q(0), world.start_q(1)};
  std::array<Vec3, 2> p_T{}, tip0{}, u0{}, n1{}, n2{};
  const double L = world.config().instrument.shaft_length_m;
  for (int a = 0; a < 2; ++a) {
    const FollowerTruth t = world.truth(a);
    p_T[a] = t.p_FP;
    tip0[a] = t.p_FI;
    u0[a] = t.shaft_axis_F;
    n1[a] = u0[a].unitOrthogonal();
    n2[a] = u0[a].cross(n1[a]);
  }
  const int steps = static_cast<int>(seconds * 1000);
  double tip_err_sum = 0.0;
  std::array<Vec3, 2> last_target = tip0;
  for (int k = 1; k <= steps; ++k) {
    const double t = k * 0.001;
    const double ramp = std::min(1.0, t / 1.0);
    const double r = 0.03 * ramp;
    for (int a = 0; a < 2; ++a) {
      const double ph = 2.0 * kPi * 0.2 * t;
      const Vec3 tip = tip0[a] + r * (std::cos(ph) - 1.0) * n1[a] + r * std::sin(ph) * n2[a] +
                       0.01 * ramp * std::sin(2.0 * kPi * 0.1 * t) * u0[a];
      const Vec3 u = (tip - p_T[a]).normalized();
      const Vec3 p_E = tip - L * u;
      const Fr3Vector q = solve_flange(q_prev[a], p_E, u);
      const Fr3Vector qd = (q - q_prev[a]) / 0.001;
      q_prev[a] = q;
      // RCM error of the commanded kinematics (DH, independent of the scene).
      const Mat4 T = dh_fk(q).flange;
      const Vec3 uc = T.block<3, 1>(0, 2);
      const Vec3 rr = p_T[a] - T.block<3, 1>(0, 3);
      f.cmd_rcm_max = std::max(f.cmd_rcm_max, (rr - uc.dot(rr) * uc).norm());
      EXPECT_TRUE(world.robot(a).write(q, qd));
      last_target[a] = tip;
    }
    EXPECT_TRUE(world.step(0.001));
    for (int a = 0; a < 2; ++a) {
      const FollowerTruth tr = world.truth(a);
      dev.push_back(tr.rcm_deviation_m);
      f.force_max = std::max(f.force_max, tr.port_lateral_force_n);
      tip_err_sum += (tr.p_FI - last_target[a]).norm();
    }
  }
  f.rcm_max = *std::max_element(dev.begin(), dev.end());
  f.rcm_p99 = percentile(dev, 0.99);
  f.tip_err_mean = tip_err_sum / static_cast<double>(2 * steps);
  return f;
}

TEST(FollowerWorld, TrocarKeepsTheShaftThroughThePortDuringRcmMotion) {
  FollowerWorld world;
  const RcmFigures f = run_rcm_circle(world, 4.0);
  std::cout << "RCM circle 3 cm/0.2 Hz, ±1 cm depth, physical trocar: RCM max " << f.rcm_max * 1e3
            << " mm, p99 " << f.rcm_p99 * 1e3 << " mm; commanded-kinematics RCM max "
            << f.cmd_rcm_max * 1e3 << " mm; peak lateral port force " << f.force_max
            << " N; mean tip error " << f.tip_err_mean * 1e3 << " mm\n";
  EXPECT_LT(f.cmd_rcm_max, 1e-6);
  EXPECT_LT(f.rcm_p99, 0.3e-3);
  EXPECT_LT(f.rcm_max, 0.8e-3);
  EXPECT_LT(f.force_max, 5.0);  // RCM-consistent motion barely loads the port
  EXPECT_LT(f.tip_err_mean, 1.0e-3);
  for (int a = 0; a < 2; ++a) {
    follower::FollowerFeedback fb;
    ASSERT_TRUE(world.robot(a).read(fb));
    EXPECT_FALSE(fb.fault);
  }
}

TEST(FollowerWorld, PortPushesBackOnALateralFlangeOffset) {
  FollowerWorld world;
  const int a = 0;
  const FollowerTruth t0 = world.truth(a);
  const Vec3 n = t0.shaft_axis_F.unitOrthogonal();
  // Same orientation, flange shifted 1 mm sideways: violates the RCM by 1 mm.
  const Fr3Vector q =
      solve_flange(world.start_q(a), t0.X_FE.translation() + 1e-3 * n, t0.shaft_axis_F, 8);
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(world.robot(a).write(q, Fr3Vector::Zero()));
    ASSERT_TRUE(world.step(0.001));
  }
  const FollowerTruth t = world.truth(a);
  std::cout << "1 mm lateral flange offset: RCM deviation " << t.rcm_deviation_m * 1e3
            << " mm, port force " << t.port_force_F.transpose() << " N\n";
  EXPECT_GT(t.rcm_deviation_m, 0.05e-3);   // the servo wins partly ...
  EXPECT_LT(t.rcm_deviation_m, 1.0e-3);    // ... the port holds partly
  EXPECT_LT(t.port_force_F.dot(n), -0.5);  // force on the shaft opposes the offset
  EXPECT_GT(t.port_lateral_force_n, 0.5);
  EXPECT_LT(std::abs(t.port_force_F.dot(t.shaft_axis_F)), 0.2 * t.port_lateral_force_n);
  // The other arm is untouched.
  EXPECT_LT(world.truth(1).port_lateral_force_n, 0.05);
}

TEST(FollowerWorld, InstrumentTouchesThePhantomAndStops) {
  FollowerWorld world;
  const int a = 0;
  const FollowerTruth t0 = world.truth(a);
  const double L = world.config().instrument.shaft_length_m;
  // Insert along the port axis from 0.12 m to 0.215 m (the phantom surface is near 0.205 m).
  Fr3Vector q_prev = world.start_q(a);
  double max_force = 0.0;
  for (int k = 1; k <= 2500; ++k) {
    const double depth = 0.12 + 0.095 * std::min(1.0, k / 2000.0);
    const Vec3 tip = t0.p_FP + depth * t0.shaft_axis_F;
    const Fr3Vector q = solve_flange(q_prev, tip - L * t0.shaft_axis_F, t0.shaft_axis_F);
    ASSERT_TRUE(world.robot(a).write(q, (q - q_prev) / 0.001));
    q_prev = q;
    ASSERT_TRUE(world.step(0.001));
    max_force = std::max(max_force, world.truth(a).contact_force_n);
  }
  const FollowerTruth t = world.truth(a);
  std::cout << "phantom contact: commanded depth 0.215 m, reached " << t.insertion_depth_m
            << " m, contact force " << t.contact_force_n << " N (peak " << max_force << " N)\n";
  EXPECT_GT(t.contact_force_n, 1.0);
  EXPECT_LT(t.insertion_depth_m, 0.213);  // stopped by the phantom, not at the command
  EXPECT_GT(t.insertion_depth_m, 0.19);
  EXPECT_EQ(world.truth(1).contact_force_n, 0.0);
}

// --- Interface contract
// ---------------------------------------------------------------------------

TEST(FollowerWorld, OutOfLimitCommandLatchesAFaultAndHolds) {
  FollowerWorld world;
  auto& robot = world.robot(0);
  follower::FollowerFeedback fb;
  Fr3Vector q = world.start_q(0);
  q[3] = fr3::kQMax[3] + 0.01;  // J4 above its limit
  EXPECT_FALSE(robot.write(q, Fr3Vector::Zero()));
  ASSERT_TRUE(robot.read(fb));
  EXPECT_TRUE(fb.fault);
  EXPECT_FALSE(robot.write(world.start_q(0), Fr3Vector::Zero()));  // latched
  for (int k = 0; k < 200; ++k) ASSERT_TRUE(world.step(0.001));
  ASSERT_TRUE(robot.read(fb));
  EXPECT_LT((fb.q_rad - world.start_q(0)).cwiseAbs().maxCoeff(), 1e-3);  // held
  world.recover(0);
  ASSERT_TRUE(robot.read(fb));
  EXPECT_FALSE(fb.fault);
  EXPECT_TRUE(robot.write(world.start_q(0), Fr3Vector::Zero()));
  Fr3Vector qd = Fr3Vector::Zero();
  qd[4] = 6.0;  // above 5.26 rad/s
  EXPECT_FALSE(robot.write(world.start_q(0), qd));
  world.recover(0);
  Fr3Vector nan = world.start_q(0);
  nan[0] = std::nan("");
  EXPECT_FALSE(robot.write(nan, Fr3Vector::Zero()));
  // The other arm is unaffected.
  EXPECT_TRUE(world.robot(1).write(world.start_q(1), Fr3Vector::Zero()));
  ASSERT_TRUE(world.robot(1).read(fb));
  EXPECT_FALSE(fb.fault);
  EXPECT_FALSE(world.step(0.0015));
  EXPECT_FALSE(world.step(0.0));
  EXPECT_TRUE(world.step(0.002));
  EXPECT_EQ(world.time_ns(), 202'000'000);  // 200 + 2 steps of 1 ms
  ASSERT_TRUE(robot.read(fb));
  EXPECT_EQ(fb.stamp_ns, world.time_ns());
}

std::vector<double> run_sequence(FollowerWorld& world, int steps) {
  for (int k = 1; k <= steps; ++k) {
    for (int a = 0; a < 2; ++a) {
      Fr3Vector q = world.start_q(a);
      q[k % 7] += 0.05 * std::sin(0.01 * k);
      EXPECT_TRUE(world.robot(a).write(q, Fr3Vector::Zero()));
    }
    EXPECT_TRUE(world.step(0.001));
  }
  std::vector<double> qpos(static_cast<std::size_t>(world.position_size()));
  world.copy_positions(qpos.data());
  return qpos;
}

TEST(FollowerWorld, SameInputsGiveBitIdenticalStates) {
  FollowerWorld w1;
  FollowerWorld w2;
  const auto a = run_sequence(w1, 600);
  const auto b = run_sequence(w2, 600);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  w1.reset();
  const auto c = run_sequence(w1, 600);
  EXPECT_EQ(std::memcmp(a.data(), c.data(), a.size() * sizeof(double)), 0);  // reset is exact
  // And the sequence actually moved the arms.
  EXPECT_GT(std::abs(a[0] - w1.start_q(0)[0]) + std::abs(a[1] - w1.start_q(0)[1]) +
                std::abs(a[2] - w1.start_q(0)[2]),
            1e-4);
}

TEST(FollowerWorld, StepReadWriteAndTruthAllocateNothing) {
  FollowerWorld world;
  follower::FollowerFeedback fb;
  Fr3Vector q = world.start_q(0);
  ASSERT_TRUE(world.step(0.001));  // warm
  double sink = 0.0;
  {
    openmaster::test::AllocGuard guard;
    for (int k = 0; k < 50; ++k) {
      q[0] = world.start_q(0)[0] + 1e-4 * k;
      const bool ok_w = world.robot(0).write(q, Fr3Vector::Zero());
      const bool ok_s = world.step(0.001);
      const bool ok_r = world.robot(0).read(fb);
      const FollowerTruth t = world.truth(0);
      sink += t.rcm_deviation_m + t.port_lateral_force_n + fb.q_rad[0] + (ok_w && ok_s && ok_r);
    }
    EXPECT_EQ(guard.allocations(), 0);
  }
  EXPECT_GT(sink, 0.0);
}

}  // namespace
}  // namespace openmaster::sim
