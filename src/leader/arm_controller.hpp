#pragma once
// Leader-arm gravity compensation (Eq. 1), 200 Hz, no allocation per cycle:
//   τ_m = S_g·g(q) + τ_b − B·q̇   per joint, clamped to ±torque_limit_nm,
// sent as an MIT command with kp = 0, kd = 0, v_des = measured q̇ and τ_ff = τ_m (the drive's
// own damping term then vanishes, so B is applied here).
//
// Feedback that is stale (older than stale_after_s), non-finite, implausibly fast, or flagged by
// status bits is not used. The controller then keeps the last valid gravity term S_g·g + τ_b for
// gravity_hold_s (kGravityHold), then holds the last valid posture with the configured PD gains
// (kDampedHold) and reports the reason. It resumes Eq. (1) after recover_after_s of valid feedback.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "devices/leader_arm.hpp"
#include "leader/config.hpp"

namespace openmaster::leader {

// q1..q8 of the console arm (6 arm joints, then the wrist joints q7, q8 with configured signs).
inline constexpr int kConsoleJoints = 8;
using ConsoleVector = Eigen::Matrix<double, kConsoleJoints, 1>;

// Source of the model gravity torque g(q) of joints 1–6 (the wrist posture changes it).
// Implementations never allocate or block in gravity(); false when it cannot be computed.
class ArmGravity {
 public:
  virtual ~ArmGravity() = default;
  [[nodiscard]] virtual bool gravity(const ConsoleVector& q, ArmVector& g_nm) noexcept = 0;
};

enum class ArmState : uint8_t { kWaiting, kActive, kGravityHold, kDampedHold };
const char* arm_state_name(ArmState s);

enum class ArmFault : uint8_t {
  kNone,
  kNoFeedback,    // nothing received yet
  kStale,         // newest feedback older than stale_after_s
  kNonFinite,     // NaN/inf in q or q̇
  kStatusBits,    // a fault_status_mask bit is set
  kNotEnabled,    // drives not enabled (require_enabled)
  kVelocity,      // |q̇| above max_velocity_rad_s
  kGravityModel,  // g(q) could not be computed
};
const char* arm_fault_name(ArmFault f);

struct ArmStatus {
  ArmState state = ArmState::kWaiting;
  ArmFault fault = ArmFault::kNone;       // reason of the current cycle (kNone when valid)
  ArmFault last_fault = ArmFault::kNone;  // latest non-none reason (stays for display)
  bool ok = false;                        // Eq. (1) running on fresh valid feedback
  bool clamped = false;                   // a joint hit its torque limit this cycle
  int64_t invalid_since_ns = -1;          // start of the current invalid stretch (−1: valid)
  int64_t last_valid_stamp_ns = -1;       // stamp of the last valid feedback, ns
  ArmVector gravity_nm{};                 // g(q) of the last valid feedback, N·m
  ArmVector torque_nm{};                  // τ_m before clamping, N·m
  ArmVector q_hold_rad{};                 // last valid posture (damped-hold target), rad
};

class ArmController {
 public:
  // gravity must outlive the controller. Throws core::ConfigError on an invalid config.
  ArmController(const ArmControlConfig& config, ArmGravity& gravity);

  // One 200 Hz cycle. q_w_rad: current wrist joint angles (q7, q8) for g(q). Writes `out`.
  const ArmStatus& update(const devices::ArmFeedback& fb, const std::array<double, 2>& q_w_rad,
                          int64_t now_ns, devices::MitCommand& out) noexcept;

  [[nodiscard]] const ArmStatus& status() const { return status_; }
  [[nodiscard]] const ArmControlConfig& config() const { return config_; }

 private:
  ArmFault check(const devices::ArmFeedback& fb, int64_t now_ns) const;

  ArmControlConfig config_;
  ArmGravity& gravity_;
  ArmStatus status_;
  ArmVector hold_ff_nm_{};  // S_g·g + τ_b of the last valid cycle
  bool have_valid_ = false;
  int64_t valid_since_ns_ = -1;
};

}  // namespace openmaster::leader
