#include <gtest/gtest.h>

#include <random>

#include "core/se3.hpp"
#include "core/units.hpp"

namespace openmaster::core {
namespace {

Quat random_quat(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Quat q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized();
}
Vec3 random_vec(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return {u(rng), u(rng), u(rng)};
}
Pose random_pose(std::mt19937_64& rng) { return make_pose(random_quat(rng), random_vec(rng, 2.0)); }

constexpr int kSamples = 5000;

TEST(Se3, ComposeWithInverseIsIdentity) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < kSamples; ++i) {
    const Pose X = random_pose(rng);
    EXPECT_TRUE(compose(X, invert(X)).isApprox(Pose::Identity(), 1e-12));
    EXPECT_TRUE(compose(invert(X), X).isApprox(Pose::Identity(), 1e-12));
    EXPECT_TRUE(invert(X).matrix().isApprox(X.matrix().inverse(), 1e-12));
  }
}

TEST(Se3, CompositionIsAssociativeAndActsOnPoints) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < kSamples; ++i) {
    const Pose A = random_pose(rng), B = random_pose(rng), C = random_pose(rng);
    EXPECT_TRUE(compose(compose(A, B), C).isApprox(compose(A, compose(B, C)), 1e-12));
    const Vec3 p = random_vec(rng, 1.0);
    EXPECT_LT((compose(A, B) * p - A * (B * p)).norm(), 1e-12);
  }
}

TEST(Se3, So3ExpLogRoundTrip) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> angle(0.0, kPi - 1e-6);
  for (int i = 0; i < kSamples; ++i) {
    const Vec3 axis = random_vec(rng, 1.0).normalized();
    const Vec3 w = axis * angle(rng);
    EXPECT_LT((log_so3(exp_so3(w)) - w).norm(), 1e-9);
    const Quat q = random_quat(rng);
    const Mat3 R = q.toRotationMatrix();
    EXPECT_TRUE(exp_so3(log_so3(R)).isApprox(R, 1e-12));
    EXPECT_LE(log_so3(R).norm(), kPi + 1e-12);
  }
  EXPECT_LT(log_so3(Mat3::Identity()).norm(), 1e-15);
}

TEST(Se3, Se3ExpLogRoundTrip) {
  std::mt19937_64 rng(4);
  for (int i = 0; i < kSamples; ++i) {
    const Pose X = random_pose(rng);
    if (Eigen::AngleAxisd(X.linear()).angle() > kPi - 1e-3)
      continue;  // log is ill-conditioned at π
    EXPECT_TRUE(exp_se3(log_se3(X)).isApprox(X, 1e-10));
  }
  // Pure translation and small rotations.
  Vec6 xi = Vec6::Zero();
  xi.head<3>() = Vec3(0.1, -0.2, 0.3);
  EXPECT_LT((exp_se3(xi).translation() - Vec3(0.1, -0.2, 0.3)).norm(), 1e-15);
  xi.tail<3>() = Vec3(1e-11, 0, 0);
  EXPECT_LT((log_se3(exp_se3(xi)) - xi).norm(), 1e-12);
}

TEST(Se3, QuaternionIdentities) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < kSamples; ++i) {
    const Quat a = random_quat(rng), b = random_quat(rng);
    EXPECT_NEAR((a * a.conjugate()).w(), 1.0, 1e-12);
    EXPECT_NEAR((a * b).norm(), 1.0, 1e-12);
    EXPECT_TRUE(
        (a * b).toRotationMatrix().isApprox(a.toRotationMatrix() * b.toRotationMatrix(), 1e-12));
    // slerp endpoints and midpoint equidistance.
    EXPECT_LT(angle_between(slerp(a, b, 0.0), a), 1e-7);
    EXPECT_LT(angle_between(slerp(a, b, 1.0), b), 1e-7);
    const Quat m = slerp(a, b, 0.5);
    EXPECT_NEAR(angle_between(a, m), angle_between(m, b), 1e-9);
  }
}

TEST(Se3, InterpolateEndpoints) {
  std::mt19937_64 rng(6);
  for (int i = 0; i < 1000; ++i) {
    const Pose A = random_pose(rng), B = random_pose(rng);
    EXPECT_TRUE(interpolate(A, B, 0.0).isApprox(A, 1e-9));
    EXPECT_TRUE(interpolate(A, B, 1.0).isApprox(B, 1e-9));
    EXPECT_LT(
        (interpolate(A, B, 0.5).translation() - 0.5 * (A.translation() + B.translation())).norm(),
        1e-12);
  }
}

TEST(SwingTwist, ReconstructsRotationAndSwingIsPerpendicular) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < kSamples; ++i) {
    const Quat q = random_quat(rng);
    const Vec3 n = random_vec(rng, 1.0).normalized();
    const SwingTwist st = swing_twist(q, n);
    EXPECT_LT(angle_between(st.swing * st.twist, q), 1e-9);
    // The twist rotates about n: its vector part is parallel to n.
    EXPECT_LT(st.twist.vec().cross(n).norm(), 1e-12);
    // The swing has no component about n.
    EXPECT_NEAR(st.swing.vec().dot(n), 0.0, 1e-9);
    // Twist angle matches the twist quaternion.
    EXPECT_LT(angle_between(quat_from_axis_angle(n, st.twist_angle), st.twist), 1e-9);
  }
}

TEST(SwingTwist, AnalyticCases) {
  const Vec3 z = Vec3::UnitZ();
  // Pure twist of 0.7 rad about z.
  EXPECT_NEAR(swing_twist(quat_from_axis_angle(z, 0.7), z).twist_angle, 0.7, 1e-12);
  EXPECT_NEAR(swing_twist(quat_from_axis_angle(z, -2.5), z).twist_angle, -2.5, 1e-12);
  // Pure swing about x gives zero twist about z.
  EXPECT_NEAR(swing_twist(quat_from_axis_angle(Vec3::UnitX(), 0.9), z).twist_angle, 0.0, 1e-12);
  // Swing then twist: q = Rx(0.4)·Rz(0.3) has twist 0.3 about z.
  const Quat q = quat_from_axis_angle(Vec3::UnitX(), 0.4) * quat_from_axis_angle(z, 0.3);
  EXPECT_NEAR(swing_twist(q, z).twist_angle, 0.3, 1e-12);
  // Twist angles near ±π wrap consistently.
  EXPECT_NEAR(std::abs(swing_twist(quat_from_axis_angle(z, kPi), z).twist_angle), kPi, 1e-9);
}

TEST(Angles, WrapAndUnwrap) {
  EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5 + 4 * kPi), 0.5, 1e-12);
  EXPECT_NEAR(wrap_angle(-0.5 - 6 * kPi), -0.5, 1e-12);

  // A ramp through several turns, fed wrapped, comes back continuous.
  // The first output is the first wrapped sample; every later one moves with the truth.
  AngleUnwrapper unwrap;
  const double offset = -7.0 - wrap_angle(-7.0);
  for (int i = 0; i <= 2000; ++i) {
    const double truth = -7.0 + 0.01 * i;
    EXPECT_NEAR(unwrap.update(wrap_angle(truth)) + offset, truth, 1e-9);
  }
  // Degrees across the 0/360 seam.
  AngleUnwrapper deg(360.0);
  EXPECT_DOUBLE_EQ(deg.update(358.0), 358.0);
  EXPECT_DOUBLE_EQ(deg.update(2.0), 362.0);
  EXPECT_DOUBLE_EQ(deg.update(359.0), 359.0);
  EXPECT_DOUBLE_EQ(deg.update(1.0), 361.0);
}

}  // namespace
}  // namespace openmaster::core
