#pragma once
// Configuration of a console arm's kinematic/dynamic model (one per arm; the same URDF serves
// both arms, left/right differences live in the leader config). Defaults describe
// models/console_arm.urdf.

#include <array>
#include <string>
#include <vector>

#include "core/se3.hpp"
#include "model/chain.hpp"

namespace openmaster::model {

// Handle point T of the console arm in link_2dof (m): on the q8 axis (link_2dof y axis through
// its origin) at the point closest to the q7 axis, which passes 1.702 mm away at
// (y = 0.072154, z = −0.001702) when q = 0: the wrist gimbal centre. See the URDF header.
inline constexpr std::array<double, 3> kConsoleArmToolXyzM = {0.0, 0.072154, 0.0};

struct ArmModelConfig {
  // URDF file; a relative path is resolved against the source directory by the caller.
  std::string urdf = "models/console_arm.urdf";
  std::string base_link;               // empty: the URDF root (dummy_link)
  std::string tip_link = "link_2dof";  // link that carries the tool point
  // Joints held at 0 and folded into their parent (the two grasp gears).
  std::vector<std::string> locked_joints = {"gear_1_joint", "gear_2_joint"};
  // Links whose inertials are scaled by mass_scale (the distal wrist module).
  std::vector<std::string> scaled_links = {"link_1dof", "link_1dof_2dof", "link_2dof",
                                           "link_gear_1", "link_gear_2"};
  // Module inertial scale, 1 (dimensionless). 1.0 keeps the tabulated 203.0 g; 207/203 = 1.0197
  // uses the weighed module mass.
  double mass_scale = 1.0;
  std::array<double, 3> tool_xyz_m = kConsoleArmToolXyzM;    // X_tip_tool translation, m
  std::array<double, 3> tool_rpy_rad = {0.0, 0.0, 0.0};      // X_tip_tool rotation (URDF rpy), rad
  std::array<double, 3> gravity_B_mps2 = {0.0, 0.0, -9.81};  // gravity in the base frame, m/s²

  template <class V>
  void visit(V& v) {
    v("urdf", urdf);
    v("base_link", base_link);
    v("tip_link", tip_link);
    v("locked_joints", locked_joints);
    v("scaled_links", scaled_links);
    v("mass_scale", mass_scale);
    v("tool_xyz_m", tool_xyz_m);
    v("tool_rpy_rad", tool_rpy_rad);
    v("gravity_B_mps2", gravity_B_mps2);
  }

  // The loader options these values describe (rpy as in URDF: R = Rz(yaw)·Ry(pitch)·Rx(roll)).
  [[nodiscard]] ChainOptions chain_options() const {
    ChainOptions o;
    o.base_link = base_link;
    o.tip_link = tip_link;
    o.locked_joints = locked_joints;
    o.scaled_links = scaled_links;
    o.mass_scale = mass_scale;
    Pose X = Pose::Identity();
    X.linear() = (Eigen::AngleAxisd(tool_rpy_rad[2], Vec3::UnitZ()) *
                  Eigen::AngleAxisd(tool_rpy_rad[1], Vec3::UnitY()) *
                  Eigen::AngleAxisd(tool_rpy_rad[0], Vec3::UnitX()))
                     .toRotationMatrix();
    X.translation() = Vec3(tool_xyz_m[0], tool_xyz_m[1], tool_xyz_m[2]);
    o.X_tip_tool = X;
    o.gravity_B = Vec3(gravity_B_mps2[0], gravity_B_mps2[1], gravity_B_mps2[2]);
    return o;
  }
};

}  // namespace openmaster::model
