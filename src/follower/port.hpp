#pragma once
// Trocar-port geometry (follower.md §3.1–3.2). The port frame P has its origin at the trocar
// point p_FP and z_P along the nominal port axis into the patient. An instrument through the port
// is described by port coordinates (pitch alpha, yaw beta, depth l, roll phi):
//   shaft axis u_P = RotX(alpha)·RotY(beta)·e_z = (sin b, −sin a cos b, cos a cos b),
//   tip p_FI = p_FP + l · R_FP u_P,   shaft frame R_FS = R_FP · RotX(alpha) · RotY(beta) ·
//   RotZ(phi).
// The only singularity is |beta| = 90°, outside every reachable cone.

#include "core/se3.hpp"
#include "follower/follower_config.hpp"

namespace openmaster::follower {

struct PortCoordinates {
  double pitch_rad = 0.0;  // alpha, about x_P
  double yaw_rad = 0.0;    // beta, about the once-rotated y
  double depth_m = 0.0;    // l, trocar → tip along the shaft
  double roll_rad = 0.0;   // phi, about the shaft axis
};

class Port {
 public:
  explicit Port(const ArmConfig& arm);
  [[nodiscard]] const core::Vec3& p_FP() const { return p_FP_; }
  [[nodiscard]] const core::Mat3& R_FP() const { return R_FP_; }
  [[nodiscard]] double depth_min_m() const { return depth_min_m_; }
  [[nodiscard]] double depth_max_m() const { return depth_max_m_; }
  [[nodiscard]] double cone_max_rad() const { return cone_max_rad_; }

  // Depth l and cone angle (rad, between shaft and z_P) of a tip position (no clamping).
  [[nodiscard]] double depth_m(const core::Vec3& p_FI) const { return (p_FI - p_FP_).norm(); }
  [[nodiscard]] double cone_angle_rad(const core::Vec3& p_FI) const;

  // Tip position → unit shaft axis in F, clamped to the cone and depth to [depth_min, depth_max];
  // returns the clamped tip. Returns false (and leaves the outputs unchanged) if the tip is
  // at the trocar point itself.
  [[nodiscard]] bool shaft_for_tip(const core::Vec3& p_FI, core::Vec3& u_F,
                                   core::Vec3& p_FI_clamped, double& depth_m) const;
  // Shaft frame R_FS for shaft axis u_F and roll phi.
  [[nodiscard]] core::Mat3 shaft_rotation(const core::Vec3& u_F, double roll_rad) const;
  // Port coordinates of a shaft frame (rotation R_FS, z = shaft axis) with tip p_FI.
  [[nodiscard]] PortCoordinates coordinates(const core::Mat3& R_FS, const core::Vec3& p_FI) const;
  // Distance of the line through p on direction u (unit) from the trocar point, m.
  [[nodiscard]] double line_distance_m(const core::Vec3& p_F, const core::Vec3& u_F) const;

 private:
  core::Vec3 p_FP_;
  core::Mat3 R_FP_;
  double depth_min_m_, depth_max_m_, cone_max_rad_;
};

}  // namespace openmaster::follower
