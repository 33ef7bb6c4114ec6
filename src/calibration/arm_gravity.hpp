#pragma once
// Arm gravity calibration (Eq. 1: τ_m = S_g·g(q) + τ_b − B·q̇). At each of a set of postures the
// arm is moved slowly through the posture in both directions at two speeds (position tracking with
// the loaded config's gravity as feed-forward). Per joint j, the commanded torque is regressed on
// the model gravity of the URDF, a constant, the direction of motion and the velocity:
//   τ_cmd,j = S_g,j·g_j(q) + τ_b,j + c_j·sign(q̇_j) + b_j·q̇_j
// so Coulomb friction (c) and viscous drag (b) separate from gravity exactly as the
// bidirectional break-away does on the wrist. Joints whose model gravity does not vary over the
// postures (J1 with a vertical axis) keep their S_g and get only τ_b.
//
// Postures come one of two ways. Commanded (the default): the console's PD moves the arm from
// posture to posture while the person keeps clear. Guided (`guided`): a person takes the arm by
// its links and brings it near each shown target while the arm floats (Eq. 1 of the loaded config,
// no position hold); the step takes the posture the arm is held at once it is within
// guided_tolerance_rad of the target and still (every |q̇_j| < still_velocity_rad_s for still_s),
// holds it there, asks the person to let go, waits for stillness again and only then runs the
// posture's sweeps — the arm then moves no more than ±sweep_rad around where the person left it.
// At the end the person takes the arm back to the start posture.

#include <array>
#include <string>
#include <vector>

#include "calibration/session.hpp"
#include "leader/config.hpp"

namespace openmaster::calibration {

struct ArmGravityOptions {
  int postures = 8;                 // number of postures around the start posture
  double spread_rad = 0.45;         // posture offsets within ±spread of the start, rad
  double sweep_rad = 0.08;          // ± sweep through each posture, rad
  double sweep_speed_rad_s = 0.08;  // passes at ±this and ±twice this, rad/s
  double move_s = 1.0;              // minimum-jerk move between postures, s
  double settle_s = 0.3;            // samples after a velocity change are skipped, s
  // Samples for this long after a late cycle (a step that took over 1.5 periods: the arm ran on
  // the previous command meanwhile and left the sweep's velocity profile) are skipped, s.
  double late_skip_s = 0.15;
  devices::ArmVector kp_nm_per_rad{40, 40, 40, 15, 15, 8};
  devices::ArmVector kd_nm_s_per_rad{1.5, 1.5, 1.5, 0.4, 0.4, 0.2};
  double min_gravity_range_nm = 0.05;  // below: S_g not identifiable on that joint, N·m
  // Guided postures (see above).
  bool guided = false;
  double guided_tolerance_rad = 0.2;   // every joint within this of the shown target, rad
  double still_velocity_rad_s = 0.03;  // every |q̇_j| below this counts as still, rad/s
  double still_s = 0.5;                // for this long, s
  double still_wait_s = 5.0;           // after Enter: wait this long for it, then ask again, s
  int guided_attempts = 3;             // prompts per posture before the step aborts
};

struct ArmGravityResult {
  devices::ArmVector S_g{}, S_g_sigma{};
  devices::ArmVector tau_b_nm{}, tau_b_sigma_nm{};
  devices::ArmVector friction_nm{};  // c_j
  devices::ArmVector viscous_nms{};  // b_j
  devices::ArmVector suggested_B{};  // N·m·s/rad
  devices::ArmVector rms_residual_nm{};
  std::array<bool, 6> scale_identified{};
  int samples = 0;
  int late_skipped = 0;  // samples skipped after late cycles
  int postures = 0;
  void apply(leader::LeaderConfig& c) const;
  [[nodiscard]] std::string summary() const;
  [[nodiscard]] std::string json() const;
};

ArmGravityResult calibrate_arm_gravity(Session& s, const ArmGravityOptions& o);

// The posture set used (start posture + offsets), for tests and the dry run.
std::vector<devices::ArmVector> arm_gravity_postures(const devices::ArmVector& centre,
                                                     const ArmGravityOptions& o);

}  // namespace openmaster::calibration
