#pragma once
// FR3 facts used by the simulated follower scene (reference/follower.md §1.1, §1.2 A, §2.1, §5.2).
// Frames: L0 = FR3 base (link0) = follower base F, L1..L7 = link frames, E = flange (L7 shifted
// 0.107 m along z). All numbers SI. These are the same facts the follower's kinematic model uses;
// the scene test checks the MuJoCo chain against an independent modified-DH computation.

#include <array>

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

// Conservative FR3 position limits (follower.md §1.2 A), rad.
inline constexpr JointArray kQMin = {-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159};
inline constexpr JointArray kQMax = {2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159};
inline constexpr JointArray kDqMax = {2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26};   // rad/s
inline constexpr JointArray kTauMax = {87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0};  // N·m

// "ready" posture: flange 0.59 m above the base, z pointing down (follower.md §1.1).
inline constexpr JointArray kReadyQ = {
    0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483};

// Link inertials (franka_description fr3 inertials, follower.md §2.1): mass kg, COM m (link frame),
// inertia about the COM with link-frame axes, kg·m², order Ixx Iyy Izz Ixy Ixz Iyz (MuJoCo
// fullinertia order). Index 0 = link0 (base), 1..7 = moving links.
struct LinkInertial {
  double mass_kg;
  std::array<double, 3> com_m;
  std::array<double, 6> inertia;
};
inline constexpr std::array<LinkInertial, kJoints + 1> kInertials = {{
    {2.3966, {-0.0172, 0.0004, 0.0745}, {0.0090, 0.0115, 0.0085, 0.0, 0.0020, 0.0}},
    {2.92747,
     {4.1e-7, -0.018125, -0.038604},
     {0.023927, 0.022482, 0.006350, 1.332e-5, -1.140e-4, -1.995e-3}},
    {2.93554,
     {0.003183, -0.074322, 0.008815},
     {0.041939, 0.025145, 0.061702, 2.026e-4, 4.078e-3, -4.225e-3}},
    {2.24490,
     {0.040702, -0.004820, -0.028973},
     {0.024101, 0.019741, 0.019044, 2.405e-3, -2.856e-3, -2.104e-3}},
    {2.61560,
     {-0.045910, 0.063049, -0.008519},
     {0.034530, 0.028882, 0.041255, 1.3226e-2, 1.0151e-2, -9.763e-4}},
    {2.32712,
     {-0.001604, 0.029254, -0.097297},
     {0.051610, 0.047877, 0.016424, -5.715e-3, -3.567e-3, 1.0674e-2}},
    {1.81704,
     {0.059713, -0.041029, -0.010169},
     {0.005412, 0.014058, 0.016081, 6.193e-3, 1.422e-3, -1.314e-3}},
    {0.62714,
     {0.004523, 0.008626, -0.016163},
     {2.109e-4, 1.772e-4, 5.993e-5, -2.433e-5, 4.564e-5, 8.744e-5}},
}};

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
