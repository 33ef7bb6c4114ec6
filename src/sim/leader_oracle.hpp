#pragma once
// Oracle calibration of Eq. (1) for a seeded simulated console: the S_g and τ_b that a perfect
// static-holding calibration of this unit would find, computed from the world's hidden truth
// (true chain and drive torque scale). Used by simulated sessions that start "calibrated" and as
// the reference the calibration procedures are checked against.

#include "devices/leader_arm.hpp"
#include "sim/leader_world.hpp"

namespace openmaster::sim {

struct ArmCalibration {
  devices::ArmVector gravity_scale{};   // S_g, 1
  devices::ArmVector bias_torque_nm{};  // τ_b, N·m
};

// Per joint, least squares of the torque the drive must be commanded to hold the arm
// (true gravity / drive scale) against the model gravity, over `samples` postures within
// ±spread_rad of q_centre (deterministic). Joints without gravity load get S_g = 1.
ArmCalibration oracle_arm_calibration(const LeaderWorld& world, int arm, const RigVector& q_centre,
                                      double spread_rad = 0.25, int samples = 200);

}  // namespace openmaster::sim
