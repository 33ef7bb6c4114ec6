#pragma once
// PiPER-class 6-joint leader arm, torque-driven through MIT-style per-joint commands.

#include <array>
#include <cstdint>

#include "devices/device.hpp"

namespace openmaster::devices {

inline constexpr int kArmJoints = 6;
using ArmVector = std::array<double, kArmJoints>;

// Arm status bits reported in ArmFeedback::status_bits.
namespace arm_status {
inline constexpr uint32_t kEnabled = 1U << 0;     // all drives enabled
inline constexpr uint32_t kEStop = 1U << 1;       // emergency stop active
inline constexpr uint32_t kJointError = 1U << 2;  // a joint driver reports an error
inline constexpr uint32_t kCollision = 1U << 3;   // collision protection tripped
inline constexpr uint32_t kCommError = 1U << 4;   // bus/communication error
inline constexpr uint32_t kOverTemperature = 1U << 5;
inline constexpr uint32_t kLimit = 1U << 6;  // joint limit reached
}  // namespace arm_status

struct ArmFeedback {
  int64_t stamp_ns = -1;      // host clock when the newest joint data arrived, ns (−1: none yet)
  ArmVector q_rad{};          // joint positions, rad
  ArmVector qd_rad_s{};       // joint velocities, rad/s
  ArmVector effort_nm{};      // drive-estimated joint torque, N·m
  ArmVector current_a{};      // drive current, A
  ArmVector temperature_c{};  // motor temperature, °C
  uint32_t status_bits = 0;   // arm_status bits
};

// One MIT command for all six joints: τ = kp·(p_des − q) + kd·(v_des − q̇) + τ_ff per joint.
struct MitCommand {
  ArmVector p_des_rad{};    // rad
  ArmVector v_des_rad_s{};  // rad/s
  ArmVector kp{};           // N·m/rad
  ArmVector kd{};           // N·m·s/rad
  ArmVector tau_ff_nm{};    // N·m
};

class LeaderArm : public Device {
 public:
  // Latest feedback. Returns false if no complete feedback has arrived since activate().
  [[nodiscard]] virtual bool read(ArmFeedback& out) noexcept = 0;
  // Sends one command (the driver clamps torque to its configured limits). False if not active.
  [[nodiscard]] virtual bool write(const MitCommand& command) noexcept = 0;
};

}  // namespace openmaster::devices
