#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "follower/fr3.hpp"
#include "follower/fr3_chain.hpp"
#include "follower/port.hpp"

namespace openmaster::follower {
namespace {

constexpr double kPi = std::numbers::pi;

Fr3Vector random_q(std::mt19937& rng) {
  Fr3Vector q;
  for (int i = 0; i < kFr3Joints; ++i) {
    std::uniform_real_distribution<double> u(kFr3QMin[static_cast<std::size_t>(i)],
                                             kFr3QMax[static_cast<std::size_t>(i)]);
    q[i] = u(rng);
  }
  return q;
}

TEST(Fr3, CheckPosesFromTheFciTable) {
  const Fr3Model model;
  Fr3Frames f;
  model.forward(Fr3Vector::Zero(), f);
  EXPECT_NEAR((f.X_FE.translation() - Vec3(0.088, 0, 0.926)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.X_FE.linear() - Vec3(1, -1, -1).asDiagonal().toDenseMatrix()).norm(), 0.0, 1e-12);
  Fr3Vector ready;
  ready << 0, -kPi / 4, 0, -3 * kPi / 4, 0, kPi / 2, kPi / 4;
  model.forward(ready, f);
  EXPECT_NEAR((f.X_FE.translation() - Vec3(0.3069, 0, 0.5903)).norm(), 0.0, 1e-4);
  EXPECT_NEAR(f.X_FE.linear().col(2).z(), -1.0, 1e-12);
  Fr3Vector home;
  home << 0, 0, 0, -kPi / 2, 0, kPi / 2, kPi / 4;
  model.forward(home, f);
  EXPECT_NEAR((f.X_FE.translation() - Vec3(0.5545, 0, 0.6245)).norm(), 0.0, 1e-4);
  // Tip 0.40 m along flange z (down), 0.15 m beyond the default trocar.
  EXPECT_NEAR((f.p_FI - Vec3(0.5545, 0, 0.2245)).norm(), 0.0, 1e-4);
}

TEST(Fr3, JacobianMatchesFiniteDifferences) {
  const Fr3Model model;
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const Fr3Vector q = random_q(rng);
    Fr3Frames f0, f1;
    Fr3Jacobian J;
    model.forward(q, f0);
    Fr3Model::flange_jacobian(f0, J);
    const double h = 1e-7;
    for (int i = 0; i < kFr3Joints; ++i) {
      Fr3Vector qh = q;
      qh[i] += h;
      model.forward(qh, f1);
      const Vec3 dv = (f1.X_FE.translation() - f0.X_FE.translation()) / h;
      const Vec3 dw = core::log_so3(f1.X_FE.linear() * f0.X_FE.linear().transpose()) / h;
      EXPECT_NEAR((dv - J.block<3, 1>(0, i)).norm(), 0.0, 1e-5);
      EXPECT_NEAR((dw - J.block<3, 1>(3, i)).norm(), 0.0, 1e-5);
    }
  }
}

TEST(Fr3, VelocityEnvelopeShrinksToZeroAtTheLimits) {
  Fr3Vector lo, hi;
  fr3_velocity_bounds(Fr3Vector::Zero(), lo, hi);  // q4 = 0 is above q4_max: no positive speed
  EXPECT_DOUBLE_EQ(hi[3], 0.0);
  Fr3Vector mid;
  for (int i = 0; i < kFr3Joints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    mid[i] = 0.5 * (kFr3QMin[k] + kFr3QMax[k]);
  }
  fr3_velocity_bounds(mid, lo, hi);
  for (int i = 0; i < kFr3Joints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    EXPECT_NEAR(hi[i], kFr3DqMax[k] - kFr3PbvTolerance_rad_s, 1e-12) << i;
    EXPECT_NEAR(lo[i], -kFr3DqMax[k] + kFr3PbvTolerance_rad_s, 1e-12) << i;
  }
  // Approaching q_max the upper bound falls monotonically and reaches 0 by the set-A limit.
  for (int i = 0; i < kFr3Joints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    Fr3Vector q = mid;
    double prev = 1e9;
    for (int s = 0; s <= 100; ++s) {
      q[i] = mid[i] + (kFr3QMax[k] - mid[i]) * s / 100.0;
      fr3_velocity_bounds(q, lo, hi);
      EXPECT_LE(hi[i], prev + 1e-12);
      prev = hi[i];
    }
    EXPECT_LT(hi[i], 0.05) << "joint " << i;
    EXPECT_LT(lo[i], -0.1) << "joint " << i;  // moving away from the limit stays allowed
  }
}

TEST(Port, CoordinatesRoundTrip) {
  ArmConfig arm;
  arm.port_F_xyzw = {0.9238795, 0.3826834, 0.0, 0.0};  // z_P tilted by 45° about x
  const Port port(arm);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ang(-0.6, 0.6), dep(0.05, 0.25), roll(-3.0, 3.0);
  for (int i = 0; i < 100; ++i) {
    const double a = ang(rng), b = ang(rng), l = dep(rng), phi = roll(rng);
    const Vec3 u_P(std::sin(b), -std::sin(a) * std::cos(b), std::cos(a) * std::cos(b));
    const Vec3 u_F = port.R_FP() * u_P;
    const Vec3 tip = port.p_FP() + l * u_F;
    const Mat3 R = port.shaft_rotation(u_F, phi);
    EXPECT_NEAR((R.col(2) - u_F).norm(), 0.0, 1e-12);
    const PortCoordinates c = port.coordinates(R, tip);
    EXPECT_NEAR(c.pitch_rad, a, 1e-9);
    EXPECT_NEAR(c.yaw_rad, b, 1e-9);
    EXPECT_NEAR(c.depth_m, l, 1e-12);
    EXPECT_NEAR(c.roll_rad, phi, 1e-9);
    EXPECT_NEAR(port.line_distance_m(tip - 0.3 * u_F, u_F), 0.0, 1e-12);
  }
}

TEST(Port, ShaftForTipClampsConeAndDepth) {
  const ArmConfig arm;
  const Port port(arm);
  Vec3 u, tip;
  double depth = 0.0;
  // Far outside the cone: straight sideways from the trocar.
  ASSERT_TRUE(port.shaft_for_tip(port.p_FP() + Vec3(0.1, 0, 0), u, tip, depth));
  EXPECT_NEAR(std::acos(u.dot(port.R_FP().col(2))), arm.cone_max_rad, 1e-12);
  EXPECT_NEAR(depth, 0.1, 1e-12);
  // Too deep.
  ASSERT_TRUE(port.shaft_for_tip(port.p_FP() + Vec3(0, 0, -0.5), u, tip, depth));
  EXPECT_DOUBLE_EQ(depth, arm.depth_max_m);
  EXPECT_NEAR((tip - (port.p_FP() + arm.depth_max_m * u)).norm(), 0.0, 1e-12);
  EXPECT_FALSE(port.shaft_for_tip(port.p_FP(), u, tip, depth));
}

#if defined(OPENMASTER_HAVE_MODEL)
TEST(Fr3Chain, ModelChainAgreesWithFixedSizeKinematics) {
  const InstrumentConfig inst;
  const model::Chain chain = make_fr3_chain(inst);
  model::Workspace ws(chain);
  const Fr3Model fr3(inst);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    const Fr3Vector q = random_q(rng);
    Fr3Frames f;
    fr3.forward(q, f);
    const model::VectorX qx = q;
    const Pose& X = model::tool_pose(chain, ws, qx);
    EXPECT_NEAR((X.translation() - f.p_FI).norm(), 0.0, 1e-12);
    EXPECT_NEAR((X.linear() - f.X_FE.linear() * fr3.R_ES()).norm(), 0.0, 1e-12);
  }
}
#endif

}  // namespace
}  // namespace openmaster::follower
