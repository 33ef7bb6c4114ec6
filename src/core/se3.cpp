#include "core/se3.hpp"

#include <cmath>

#include "core/units.hpp"

namespace openmaster::core {

namespace {
Mat3 hat(const Vec3& w) {
  Mat3 m;
  m << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return m;
}
}  // namespace

Pose make_pose(const Quat& q, const Vec3& p) {
  Pose X = Pose::Identity();
  X.linear() = q.normalized().toRotationMatrix();
  X.translation() = p;
  return X;
}

Pose invert(const Pose& X_AB) {
  Pose X_BA = Pose::Identity();
  X_BA.linear() = X_AB.linear().transpose();
  X_BA.translation() = -(X_BA.linear() * X_AB.translation());
  return X_BA;
}

Mat3 exp_so3(const Vec3& omega) {
  const double theta = omega.norm();
  if (theta < 1e-12) return Mat3::Identity() + hat(omega);
  return Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
}

Vec3 log_so3(const Mat3& R) {
  Quat q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // angle in [0, π]
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() / s * angle;
}

Pose exp_se3(const Vec6& xi) {
  const Vec3 v = xi.head<3>();
  const Vec3 w = xi.tail<3>();
  const double theta = w.norm();
  const Mat3 W = hat(w);
  Mat3 V;
  if (theta < 1e-9) {
    V = Mat3::Identity() + 0.5 * W + W * W / 6.0;
  } else {
    const double t2 = theta * theta;
    V = Mat3::Identity() + (1.0 - std::cos(theta)) / t2 * W +
        (theta - std::sin(theta)) / (t2 * theta) * W * W;
  }
  Pose X = Pose::Identity();
  X.linear() = exp_so3(w);
  X.translation() = V * v;
  return X;
}

Vec6 log_se3(const Pose& X) {
  const Vec3 w = log_so3(X.linear());
  const double theta = w.norm();
  const Mat3 W = hat(w);
  Mat3 V_inv;
  if (theta < 1e-9) {
    V_inv = Mat3::Identity() - 0.5 * W + W * W / 12.0;
  } else {
    const double half = 0.5 * theta;
    const double coef = (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
    V_inv = Mat3::Identity() - 0.5 * W + coef * W * W;
  }
  Vec6 xi;
  xi.head<3>() = V_inv * X.translation();
  xi.tail<3>() = w;
  return xi;
}

Quat quat_from_axis_angle(const Vec3& axis, double angle) {
  const double n = axis.norm();
  if (n < 1e-15) return Quat::Identity();
  return Quat(Eigen::AngleAxisd(angle, axis / n));
}

Quat slerp(const Quat& a, const Quat& b, double t) { return a.slerp(t, b).normalized(); }

Pose interpolate(const Pose& X_a, const Pose& X_b, double t) {
  const Quat qa(X_a.linear());
  const Quat qb(X_b.linear());
  return make_pose(slerp(qa, qb, t), (1.0 - t) * X_a.translation() + t * X_b.translation());
}

double angle_between(const Quat& a, const Quat& b) { return a.angularDistance(b); }

SwingTwist swing_twist(const Quat& q_in, const Vec3& axis) {
  const Vec3 n = axis.normalized();
  Quat q = q_in.normalized();
  const double proj = q.vec().dot(n);
  Quat twist(q.w(), proj * n.x(), proj * n.y(), proj * n.z());
  const double norm = twist.norm();
  if (norm < 1e-12) {
    // q is a rotation by π about an axis ⟂ n: the twist is undefined; take identity.
    twist = Quat::Identity();
  } else {
    twist.coeffs() /= norm;
  }
  const Quat swing = q * twist.conjugate();
  // Signed angle about n.
  const double angle = wrap_angle(2.0 * std::atan2(twist.vec().dot(n), twist.w()));
  return SwingTwist{swing.normalized(), twist, angle};
}

}  // namespace openmaster::core
