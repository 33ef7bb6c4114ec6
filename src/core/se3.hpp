#pragma once
// Rigid-body helpers over Eigen. Frames are written X_AB = pose of frame B in frame A
// (DESIGN.md §3): X_AC = X_AB * X_BC, p_A = X_AB * p_B. Rotations are unit quaternions
// (Eigen order w,x,y,z internally; wire order x,y,z,w).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace openmaster::core {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;
using Pose = Eigen::Isometry3d;

// Pose from rotation and translation.
Pose make_pose(const Quat& q, const Vec3& p);
// X_AC = X_AB · X_BC.
inline Pose compose(const Pose& X_AB, const Pose& X_BC) { return X_AB * X_BC; }
// X_BA from X_AB (rigid inverse, no general matrix inversion).
Pose invert(const Pose& X_AB);

// SO(3) exponential: rotation vector (axis·angle, rad) → rotation matrix.
Mat3 exp_so3(const Vec3& omega);
// SO(3) logarithm: rotation matrix → rotation vector with angle in [0, π].
Vec3 log_so3(const Mat3& R);
// SE(3) exponential of a twist ξ = (v, ω) (linear first, then angular).
Pose exp_se3(const Vec6& xi);
// SE(3) logarithm, inverse of exp_se3.
Vec6 log_se3(const Pose& X);

// Quaternion from axis (need not be normalised) and angle (rad).
Quat quat_from_axis_angle(const Vec3& axis, double angle);
// Shortest-path spherical interpolation, t ∈ [0,1].
Quat slerp(const Quat& a, const Quat& b, double t);
// Pose interpolation: translation linear, rotation slerp.
Pose interpolate(const Pose& X_a, const Pose& X_b, double t);
// Angle (rad, in [0, π]) of the relative rotation between two orientations.
double angle_between(const Quat& a, const Quat& b);

// Swing–twist decomposition of q about a unit axis n (expressed in the frame q acts in):
// q = swing · twist, twist a rotation about n, swing a rotation about an axis ⟂ n.
struct SwingTwist {
  Quat swing;
  Quat twist;
  double twist_angle;  // rad, in (−π, π], signed about n
};
SwingTwist swing_twist(const Quat& q, const Vec3& axis);

}  // namespace openmaster::core
