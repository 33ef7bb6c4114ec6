#pragma once
// Master-state estimation (Eq. 3, DESIGN.md §4): M(t) = {X_WT, q_w, g, c} plus flags, seq and
// stamps, one per hand at 200 Hz, no allocation per update.
//
// The leader part does not depend on `link`; MasterSample has the fields of link::MasterState
// one for one (same names, units, frames and flag bits) and to_master_state() copies it into any
// struct with those fields, so the app layer converts with one call:
//   link::MasterState m; leader::to_master_state(sample, m);

#include <array>
#include <cstdint>

#include "core/se3.hpp"
#include "leader/arm_controller.hpp"
#include "leader/config.hpp"
#include "leader/grasp.hpp"
#include "leader/wrist_controller.hpp"

namespace openmaster::leader {

// Flag bits, identical to link::master_flags (checked by tests/leader).
namespace sample_flags {
inline constexpr uint8_t kValid = 1U << 0;    // pose computed from fresh, valid arm feedback
inline constexpr uint8_t kWristOk = 1U << 1;  // both wrist axes fresh and valid
inline constexpr uint8_t kGraspOk = 1U << 2;  // grasp stream fresh and in range
inline constexpr uint8_t kArmOk = 1U << 3;    // arm controller running Eq. (1), not faulted
}  // namespace sample_flags
inline constexpr uint8_t kSampleVersion = 1;

struct MasterSample {
  int64_t stamp_ns = 0;  // cycle time at sampling, ns
  uint32_t seq = 0;      // +1 per sample
  uint8_t side = 0;      // 0 right, 1 left
  uint8_t clutch = 0;    // 1 engaged (following), 0 released
  uint8_t flags = 0;     // sample_flags
  uint8_t version = kSampleVersion;
  std::array<double, 3> position_W_m{};                  // p_WT, m
  std::array<double, 4> orientation_W_xyzw{0, 0, 0, 1};  // R_WT quaternion x y z w
  std::array<double, 2> wrist_rad{};                     // q7, q8 (configured signs), rad
  double grasp = 0.0;                                    // 0 open … 1 closed
  // Not on the wire: source stamps for diagnostics and latency accounting.
  int64_t arm_stamp_ns = -1;
  int64_t wrist_stamp_ns = -1;  // older of the two axes
  int64_t grasp_stamp_ns = -1;
};

template <class M>
void to_master_state(const MasterSample& s, M& out) {
  out.stamp_ns = s.stamp_ns;
  out.seq = s.seq;
  out.side = static_cast<decltype(out.side)>(s.side);
  out.clutch = s.clutch;
  out.flags = s.flags;
  out.version = s.version;
  out.position_W_m = s.position_W_m;
  out.orientation_W_xyzw = s.orientation_W_xyzw;
  out.wrist_rad = s.wrist_rad;
  out.grasp = s.grasp;
}

// Tool pose of the console arm, X_BT(q) in the arm base frame B. No allocation or blocking.
class ToolKinematics {
 public:
  virtual ~ToolKinematics() = default;
  [[nodiscard]] virtual bool tool_pose(const ConsoleVector& q, core::Pose& X_BT) noexcept = 0;
};

struct EstimatorInput {
  int64_t now_ns = 0;
  const devices::ArmFeedback* arm = nullptr;  // latest arm feedback (nullptr: none)
  const ArmStatus* arm_status = nullptr;      // status of the arm controller this cycle
  std::array<double, 2> wrist_rad{};          // q7, q8 (WristAxisController::joint_angle)
  std::array<bool, 2> wrist_ok{};             // WristAxisStatus::ok per axis
  std::array<int64_t, 2> wrist_stamp_ns{-1, -1};
  const GraspStatus* grasp = nullptr;
  const ClutchStatus* clutch = nullptr;
};

class MasterStateEstimator {
 public:
  // X_WB: pose of the arm base B in the console world W. kinematics must outlive this.
  MasterStateEstimator(Side side, const core::Pose& X_WB, ToolKinematics& kinematics);

  // One cycle: FK through q1..q8, flags, seq. While the pose cannot be computed from valid
  // feedback the last valid pose is repeated with kValid/kArmOk cleared.
  const MasterSample& update(const EstimatorInput& in) noexcept;
  [[nodiscard]] const MasterSample& sample() const { return sample_; }
  [[nodiscard]] const core::Pose& X_WT() const { return X_WT_; }

 private:
  Side side_;
  core::Pose X_WB_;
  ToolKinematics& kinematics_;
  MasterSample sample_;
  core::Pose X_WT_ = core::Pose::Identity();
  uint32_t next_seq_ = 0;
};

// X_WB from PlacementConfig.base_xyz_m / base_rpy_rad (roll about x, then pitch y, then yaw z).
core::Pose pose_from_xyz_rpy(const std::array<double, 3>& xyz, const std::array<double, 3>& rpy);

}  // namespace openmaster::leader
