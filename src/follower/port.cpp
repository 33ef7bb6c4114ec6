#include "follower/port.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::follower {

using core::Mat3;
using core::Vec3;

Port::Port(const ArmConfig& arm)
    : p_FP_(arm.trocar_F_m[0], arm.trocar_F_m[1], arm.trocar_F_m[2]),
      R_FP_(
          core::Quat(arm.port_F_xyzw[3], arm.port_F_xyzw[0], arm.port_F_xyzw[1], arm.port_F_xyzw[2])
              .normalized()
              .toRotationMatrix()),
      depth_min_m_(arm.depth_min_m),
      depth_max_m_(arm.depth_max_m),
      cone_max_rad_(arm.cone_max_rad) {}

double Port::cone_angle_rad(const Vec3& p_FI) const {
  const Vec3 r = R_FP_.transpose() * (p_FI - p_FP_);
  const double l = r.norm();
  if (l <= 0.0) return 0.0;
  return std::acos(std::clamp(r.z() / l, -1.0, 1.0));
}

bool Port::shaft_for_tip(const Vec3& p_FI, Vec3& u_F, Vec3& p_FI_clamped, double& depth) const {
  Vec3 r = R_FP_.transpose() * (p_FI - p_FP_);
  const double l = r.norm();
  if (!(l > 1e-9)) return false;
  Vec3 u = r / l;
  const double cone = std::acos(std::clamp(u.z(), -1.0, 1.0));
  if (cone > cone_max_rad_) {
    const double lateral = std::hypot(u.x(), u.y());
    const double s = std::sin(cone_max_rad_);
    u = lateral > 1e-12 ? Vec3(s * u.x() / lateral, s * u.y() / lateral, std::cos(cone_max_rad_))
                        : Vec3(s, 0.0, std::cos(cone_max_rad_));
  }
  depth = std::clamp(l, depth_min_m_, depth_max_m_);
  u_F = R_FP_ * u;
  p_FI_clamped = p_FP_ + depth * u_F;
  return true;
}

Mat3 Port::shaft_rotation(const Vec3& u_F, double roll_rad) const {
  const Vec3 u = R_FP_.transpose() * u_F;
  const double beta = std::asin(std::clamp(u.x(), -1.0, 1.0));
  const double alpha = std::atan2(-u.y(), u.z());
  return R_FP_ * (Eigen::AngleAxisd(alpha, Vec3::UnitX()) * Eigen::AngleAxisd(beta, Vec3::UnitY()) *
                  Eigen::AngleAxisd(roll_rad, Vec3::UnitZ()))
                     .toRotationMatrix();
}

PortCoordinates Port::coordinates(const Mat3& R_FS, const Vec3& p_FI) const {
  const Mat3 M = R_FP_.transpose() * R_FS;
  const Vec3 u = M.col(2);
  PortCoordinates c;
  c.yaw_rad = std::asin(std::clamp(u.x(), -1.0, 1.0));
  c.pitch_rad = std::atan2(-u.y(), u.z());
  const Mat3 G =
      (Eigen::AngleAxisd(c.pitch_rad, Vec3::UnitX()) * Eigen::AngleAxisd(c.yaw_rad, Vec3::UnitY()))
          .toRotationMatrix();
  const Mat3 Rz = G.transpose() * M;  // ≈ RotZ(phi)
  c.roll_rad = std::atan2(Rz(1, 0), Rz(0, 0));
  c.depth_m = (p_FI - p_FP_).dot(R_FS.col(2));
  return c;
}

double Port::line_distance_m(const Vec3& p_F, const Vec3& u_F) const {
  const Vec3 d = p_FP_ - p_F;
  return (d - u_F * u_F.dot(d)).norm();
}

}  // namespace openmaster::follower
