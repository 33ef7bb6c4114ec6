#pragma once
// FR3 kinematics and limits (follower.md §1): the FCI modified-DH chain (Craig convention,
// identical for FR3 and Panda), the conservative FR3 joint limits (set A) and the libfranka
// position-dependent velocity envelope. Fixed-size, allocation-free forward kinematics and
// flange Jacobian for the 1 kHz RCM controller.
// Frames: F arm base, J_i joint i frame (z = joint axis), E flange, I instrument tip.

#include <array>

#include "core/se3.hpp"
#include "follower/follower_config.hpp"
#include "follower/follower_robot.hpp"

namespace openmaster::follower {

using core::Mat3;
using core::Pose;
using core::Vec3;
using Fr3Jacobian = Eigen::Matrix<double, 6, kFr3Joints>;  // rows: linear (3), angular (3)

// Modified-DH row i: T_{i-1,i} = RotX(alpha) · TransX(a) · RotZ(q_i) · TransZ(d).
struct DhRow {
  double a_m;
  double d_m;
  double alpha_rad;
};
inline constexpr std::array<DhRow, kFr3Joints> kFr3Dh{{
    {0.0, 0.333, 0.0},
    {0.0, 0.0, -std::numbers::pi / 2.0},
    {0.0, 0.316, std::numbers::pi / 2.0},
    {0.0825, 0.0, std::numbers::pi / 2.0},
    {-0.0825, 0.384, -std::numbers::pi / 2.0},
    {0.0, 0.0, std::numbers::pi / 2.0},
    {0.088, 0.0, std::numbers::pi / 2.0},
}};
inline constexpr double kFr3FlangeD_m = 0.107;  // joint 7 frame → flange along z, m

// Conservative FR3 position limits (set A), rad; velocity, acceleration, torque limits.
inline constexpr std::array<double, kFr3Joints> kFr3QMin{-2.7437, -1.7837, -2.9007, -3.0421,
                                                         -2.8065, 0.5445,  -3.0159};
inline constexpr std::array<double, kFr3Joints> kFr3QMax{2.7437, 1.7837, 2.9007, -0.1518,
                                                         2.8065, 4.5169, 3.0159};
inline constexpr std::array<double, kFr3Joints> kFr3DqMax{2.62, 2.62, 2.62, 2.62,
                                                          5.26, 4.18, 5.26};             // rad/s
inline constexpr std::array<double, kFr3Joints> kFr3DdqMax{10, 10, 10, 10, 10, 10, 10};  // rad/s²
inline constexpr std::array<double, kFr3Joints> kFr3TauMax{87, 87, 87, 87, 12, 12, 12};  // N·m

// Link inertials (franka_description fr3 inertials, follower.md §2.1), the one copy used by the
// follower's chain and by the simulated scene: mass kg, COM m in the link (= modified-DH joint)
// frame, inertia about the COM with link-frame axes, kg·m², order Ixx Iyy Izz Ixy Ixz Iyz.
// Index 0 = link0 (base, fixed), 1..7 = the moving links.
struct Fr3LinkInertial {
  double mass_kg;
  std::array<double, 3> com_m;
  std::array<double, 6> inertia;
};
inline constexpr std::array<Fr3LinkInertial, kFr3Joints + 1> kFr3LinkInertials{{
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

// Position-based velocity envelope (libfranka FR3 constants, follower.md §1.2 C):
//   upper_i = min(dq_max, max(0, −offset + sqrt(max(0, 2·ddq_dec·(q_max' − q)))))
//   lower_i = max(−dq_max, min(0, offset − sqrt(max(0, 2·ddq_dec·(q − q_min')))))
struct Fr3Pbv {
  std::array<double, kFr3Joints> offset_rad_s{0.30, 0.20, 0.20, 0.30, 0.35, 0.35, 0.35};
  std::array<double, kFr3Joints> two_ddq_dec_rad_s2{12.0, 5.17, 7.00, 8.00, 34.0, 11.0, 34.0};
  std::array<double, kFr3Joints> q_max_rad{2.7501, 1.7918, 2.9065, -0.1458, 2.8101, 4.5205, 3.0196};
  std::array<double, kFr3Joints> q_min_rad{-2.7501, -1.7918, -2.9065, -3.0481,
                                           -2.8101, 0.54092, -3.0196};
};
inline constexpr double kFr3PbvTolerance_rad_s = 1e-3;

// Allowed joint velocity bounds at q (lower ≤ 0 ≤ upper), rad/s, including libfranka's tolerance.
void fr3_velocity_bounds(const Fr3Vector& q, Fr3Vector& lower, Fr3Vector& upper);

// Fr3Vector from / to std::array.
Fr3Vector to_vector(const std::array<double, kFr3Joints>& a);

// Forward kinematics result (all in F).
struct Fr3Frames {
  std::array<Pose, kFr3Joints> X_FJ;  // joint frames; column 2 of the rotation is the axis
  Pose X_FE = Pose::Identity();       // flange
  Vec3 p_FI = Vec3::Zero();           // instrument tip (shaft_length along flange z)
};

// The FR3 with a coaxial straight instrument. Immutable after construction; calls are const,
// allocation-free and thread-compatible.
class Fr3Model {
 public:
  explicit Fr3Model(const InstrumentConfig& instrument = {});
  void forward(const Fr3Vector& q, Fr3Frames& out) const;
  // Geometric Jacobian of the flange origin in F from a forward() result: [v; ω] = J q̇.
  static void flange_jacobian(const Fr3Frames& frames, Fr3Jacobian& J);
  [[nodiscard]] double shaft_length_m() const { return shaft_length_m_; }
  [[nodiscard]] const Mat3& R_ES() const { return R_ES_; }  // shaft frame in the flange frame

 private:
  double shaft_length_m_;
  Mat3 R_ES_;
  // cos/sin of each DH alpha (constants: computed once, the same values forward() used to
  // compute on every call).
  std::array<double, kFr3Joints> cos_alpha_{}, sin_alpha_{};
};

}  // namespace openmaster::follower
