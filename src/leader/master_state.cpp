#include "leader/master_state.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::leader {

core::Pose pose_from_xyz_rpy(const std::array<double, 3>& xyz, const std::array<double, 3>& rpy) {
  // URDF convention: R = Rz(yaw)·Ry(pitch)·Rx(roll).
  const core::Mat3 R = (Eigen::AngleAxisd(rpy[2], core::Vec3::UnitZ()) *
                        Eigen::AngleAxisd(rpy[1], core::Vec3::UnitY()) *
                        Eigen::AngleAxisd(rpy[0], core::Vec3::UnitX()))
                           .toRotationMatrix();
  core::Pose X = core::Pose::Identity();
  X.linear() = R;
  X.translation() = core::Vec3(xyz[0], xyz[1], xyz[2]);
  return X;
}

MasterStateEstimator::MasterStateEstimator(Side side, const core::Pose& X_WB,
                                           ToolKinematics& kinematics)
    : side_(side), X_WB_(X_WB), kinematics_(kinematics) {
  sample_.side = static_cast<uint8_t>(side_);
}

const MasterSample& MasterStateEstimator::update(const EstimatorInput& in) noexcept {
  MasterSample& s = sample_;
  s.stamp_ns = in.now_ns;
  s.seq = next_seq_++;
  s.side = static_cast<uint8_t>(side_);
  s.version = kSampleVersion;
  uint8_t flags = 0;

  const bool arm_ok = in.arm != nullptr && in.arm_status != nullptr && in.arm_status->ok;
  const bool wrist_ok = in.wrist_ok[0] && in.wrist_ok[1];
  bool wrist_finite = std::isfinite(in.wrist_rad[0]) && std::isfinite(in.wrist_rad[1]);
  if (wrist_ok && wrist_finite) {
    s.wrist_rad = in.wrist_rad;
    s.wrist_stamp_ns = std::min(in.wrist_stamp_ns[0], in.wrist_stamp_ns[1]);
    flags |= sample_flags::kWristOk;
  }
  if (arm_ok) {
    flags |= sample_flags::kArmOk;
    ConsoleVector q;
    for (int j = 0; j < devices::kArmJoints; ++j) q[j] = in.arm->q_rad[static_cast<std::size_t>(j)];
    // The pose needs q7, q8; with the wrist not ok the last published wrist angles are used.
    q[6] = s.wrist_rad[0];
    q[7] = s.wrist_rad[1];
    core::Pose X_BT = core::Pose::Identity();
    if (kinematics_.tool_pose(q, X_BT)) {
      const core::Pose X_WT = X_WB_ * X_BT;
      const core::Vec3 p = X_WT.translation();
      core::Quat quat(X_WT.linear());
      quat.normalize();
      const bool finite = p.allFinite() && quat.coeffs().allFinite();
      if (finite) {
        X_WT_ = X_WT;
        s.position_W_m = {p.x(), p.y(), p.z()};
        s.orientation_W_xyzw = {quat.x(), quat.y(), quat.z(), quat.w()};
        s.arm_stamp_ns = in.arm->stamp_ns;
        flags |= sample_flags::kValid;
      }
    }
  }
  if (in.grasp != nullptr && in.grasp->ok) {
    s.grasp = in.grasp->grasp;
    s.grasp_stamp_ns = in.grasp->stamp_ns;
    flags |= sample_flags::kGraspOk;
  }
  // The debounced pedal (a stale pedal already reads released).
  s.clutch = (in.clutch != nullptr && in.clutch->engaged) ? 1 : 0;
  s.flags = flags;
  return s;
}

}  // namespace openmaster::leader
