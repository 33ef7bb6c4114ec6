#pragma once
// FR3 facts used by the simulated follower scene (reference/follower.md §1.1, §1.2 A, §2.1, §5.2).
// Frames: L0 = FR3 base (link0) = follower base F, L1..L7 = link frames, E = flange (L7 shifted
// 0.107 m along z). All numbers SI. Limits and inertials are the follower part's
// (follower/fr3.hpp); the scene test checks the MuJoCo chain against an independent modified-DH
// computation.

#include <array>

#include "follower/fr3.hpp"

namespace openmaster::sim::fr3 {

inline constexpr int kJoints = 7;
using JointArray = std::array<double, kJoints>;

// Parent → child joint origins (URDF/MJCF form of the modified-DH chain, follower.md §1.1).
// Body quaternion (w, x, y, z), unnormalised as in the table; MuJoCo normalises.
struct LinkOrigin {
  std::array<double, 3> pos_m;
  std::array<double, 4> quat_wxyz;
};
inline constexpr std::array<LinkOrigin, kJoints> kLinkOrigins = {{
    {{0.0, 0.0, 0.333}, {1.0, 0.0, 0.0, 0.0}},
    {{0.0, 0.0, 0.0}, {1.0, -1.0, 0.0, 0.0}},
    {{0.0, -0.316, 0.0}, {1.0, 1.0, 0.0, 0.0}},
    {{0.0825, 0.0, 0.0}, {1.0, 1.0, 0.0, 0.0}},
    {{-0.0825, 0.384, 0.0}, {1.0, -1.0, 0.0, 0.0}},
    {{0.0, 0.0, 0.0}, {1.0, 1.0, 0.0, 0.0}},
    {{0.088, 0.0, 0.0}, {1.0, 1.0, 0.0, 0.0}},
}};
inline constexpr double kFlangeOffsetM = 0.107;  // L7 → flange E along z, m

// Conservative FR3 limits (follower.md §1.2 A): the follower part's values.
inline constexpr const JointArray& kQMin = follower::kFr3QMin;      // rad
inline constexpr const JointArray& kQMax = follower::kFr3QMax;      // rad
inline constexpr const JointArray& kDqMax = follower::kFr3DqMax;    // rad/s
inline constexpr const JointArray& kTauMax = follower::kFr3TauMax;  // N·m

// "ready" posture: flange 0.59 m above the base, z pointing down (follower.md §1.1).
inline constexpr JointArray kReadyQ = {
    0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483};

// Link inertials: the follower part's table (index 0 = link0, 1..7 = moving links).
using LinkInertial = follower::Fr3LinkInertial;
inline constexpr const auto& kInertials = follower::kFr3LinkInertials;

// Joint friction/armature identified in torque control (follower.md §2.1, menagerie 2025).
inline constexpr JointArray kDamping = {0.21, 0.21, 0.21, 0.21, 0.21, 0.21, 0.21};  // N·m·s/rad
inline constexpr JointArray kArmature = {0.195, 0.195, 0.195, 0.195, 0.074, 0.074, 0.074};  // kg·m²
inline constexpr JointArray kFrictionLoss = {1.137, 1.137, 1.137, 1.137,
                                             0.763, 0.44,  0.248};  // N·m

// Stiff inner servo (follower.md §5.2: menagerie kp ×3, kv ×0.4).
inline constexpr JointArray kServoKp = {13500.0, 13500.0, 10500.0, 10500.0,
                                        6000.0,  6000.0,  6000.0};                      // N·m/rad
inline constexpr JointArray kServoKv = {180.0, 180.0, 140.0, 140.0, 80.0, 80.0, 80.0};  // N·m·s/rad

// Self-collision capsules of franka_description, used as visual/collision shapes
// (follower.md §5.2): link index, from, to (link frame, m), radius m.
struct Capsule {
  int link;
  std::array<double, 3> from_m;
  std::array<double, 3> to_m;
  double radius_m;
};
inline constexpr std::array<Capsule, 10> kCapsules = {{
    {0, {-0.09, 0.0, 0.06}, {-0.06, 0.0, 0.06}, 0.06},
    {1, {0.0, 0.0, -0.333}, {0.0, 0.0, -0.05}, 0.06},
    {2, {0.0, 0.0, -0.06}, {0.0, 0.0, 0.06}, 0.06},
    {3, {0.0, 0.0, -0.22}, {0.0, 0.0, -0.07}, 0.06},
    {4, {0.0, 0.0, -0.06}, {0.0, 0.0, 0.06}, 0.06},
    {5, {0.0, 0.0, -0.31}, {0.0, 0.0, -0.21}, 0.06},
    {5, {0.0, 0.08, -0.20}, {0.0, 0.08, -0.06}, 0.025},
    {6, {0.0, 0.0, -0.07}, {0.0, 0.0, 0.01}, 0.05},
    {7, {0.0, 0.0, -0.06}, {0.0, 0.0, 0.08}, 0.04},
    // x-capsule at (0.06, 0, 0.082), length 0.01, in a frame rotated +pi/4 about z.
    {7,
     {0.06 * 0.7071067811865476 - 0.005 * 0.7071067811865476,
      0.06 * 0.7071067811865476 - 0.005 * 0.7071067811865476, 0.082},
     {0.06 * 0.7071067811865476 + 0.005 * 0.7071067811865476,
      0.06 * 0.7071067811865476 + 0.005 * 0.7071067811865476, 0.082},
     0.03},
}};

}  // namespace openmaster::sim::fr3
