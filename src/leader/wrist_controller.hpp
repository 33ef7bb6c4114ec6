#pragma once
// Direct-drive wrist control (DESIGN.md §5 "Wrist"), one WristAxisController per axis at 200 Hz.
//
// Motion-gated law (mode motion_gated), in commanded current, motor sign:
//   i = γ(t)·(k_g·i_g(q7, q8) + k_f·i_f(q7, q8)·d)
// with i_g = (i⁺ + i⁻)/2 and i_f = (i⁺ − i⁻)/2 (Eq. 2) interpolated continuously over the
// break-away table (BreakawayTable), d the last detected direction of motion and γ ∈ [0, 1] the
// motion gate: it opens (smooth ramp) when the filtered velocity exceeds the on threshold and
// closes after the velocity stayed below the off threshold for the hold-off time, so the output
// falls to zero at rest, where friction holds the handle. Mode current_on reproduces the earlier
// constant-current holding (|i| = current_on_a, signed like the gravity current). The output is
// clamped to current_limit_a × the thermal limit fraction; stale or invalid feedback commands 0 A.

#include <array>
#include <cstdint>
#include <vector>

#include "devices/wrist_motor.hpp"
#include "leader/config.hpp"
#include "leader/thermal.hpp"

namespace openmaster::leader {

// Continuous interpolation of Eq. (2) over scattered postures: inverse-distance weighting
// (Shepard) in (q7, q8); exact at the table postures, continuous everywhere.
class BreakawayTable {
 public:
  struct Currents {
    std::array<double, 2> gravity_a{};   // i_g per axis, A
    std::array<double, 2> friction_a{};  // i_f per axis, A (≥ 0)
  };
  BreakawayTable(const std::vector<BreakawayPoint>& points, double power);
  [[nodiscard]] Currents lookup(const std::array<double, 2>& q_rad) const noexcept;
  [[nodiscard]] std::size_t size() const { return gravity_.size(); }

 private:
  std::vector<std::array<double, 2>> q_, gravity_, friction_;
  double power_;
};

enum class WristAxisState : uint8_t { kWaiting, kRest, kAssist, kCurrentOn, kOff, kFault };
const char* wrist_axis_state_name(WristAxisState s);

enum class WristFault : uint8_t { kNone, kNoFeedback, kStale, kNonFinite, kDriveError };
const char* wrist_fault_name(WristFault f);

struct WristAxisStatus {
  WristAxisState state = WristAxisState::kWaiting;
  WristFault fault = WristFault::kNone;  // current reason (kNone when healthy)
  bool ok = false;                       // feedback fresh and valid
  double command_a = 0.0;                // commanded current (motor sign), A
  double gravity_a = 0.0;                // interpolated i_g, A
  double friction_a = 0.0;               // interpolated i_f, A
  double gate = 0.0;                     // motion gate γ after shaping, 0…1
  double velocity_rad_s = 0.0;           // filtered velocity (motor sign), rad/s
  double torque_nm = 0.0;                // K_t × ratio × command: expected shaft torque, N·m
  ThermalStatus thermal;
};

class WristAxisController {
 public:
  // axis: 0 = q7, 1 = q8. Allocates at construction only; throws core::ConfigError.
  WristAxisController(const WristConfig& config, int axis);

  // Joint angle of this axis from the drive's shaft angle: q = sign·(angle − zero_offset), rad.
  [[nodiscard]] double joint_angle(double motor_angle_rad) const;

  // One cycle. fb: this axis' feedback; q_w: both wrist joint angles (configured signs) for the
  // posture lookup; now_ns: cycle time. Returns the current to send (also in status().command_a).
  double update(const devices::WristFeedback& fb, const std::array<double, 2>& q_w_rad,
                int64_t now_ns) noexcept;

  [[nodiscard]] const WristAxisStatus& status() const { return status_; }
  [[nodiscard]] const ThermalModel& thermal() const { return thermal_; }
  void set_mode(WristMode mode) { config_.mode = mode; }
  // Restarts the thermal estimate (e.g. from a known temperature).
  void reset_thermal(double temperature_c) { thermal_.reset(temperature_c); }

 private:
  WristFault check(const devices::WristFeedback& fb, int64_t now_ns) const;

  WristConfig config_;
  int axis_;
  BreakawayTable table_;
  ThermalModel thermal_;
  WristAxisStatus status_;
  int64_t last_now_ns_ = -1;
  bool moving_ = false;
  bool thermal_seeded_ = false;
  double rest_timer_s_ = 0.0;
  double gate_linear_ = 0.0;
  double direction_ = 0.0;
  double velocity_filtered_ = 0.0;
  double last_command_a_ = 0.0;
};

}  // namespace openmaster::leader
