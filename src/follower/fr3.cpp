#include "follower/fr3.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::follower {

Fr3Vector to_vector(const std::array<double, kFr3Joints>& a) {
  Fr3Vector v;
  for (int i = 0; i < kFr3Joints; ++i) v[i] = a[static_cast<std::size_t>(i)];
  return v;
}

void fr3_velocity_bounds(const Fr3Vector& q, Fr3Vector& lower, Fr3Vector& upper) {
  static constexpr Fr3Pbv kPbv{};
  for (int i = 0; i < kFr3Joints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double up =
        -kPbv.offset_rad_s[k] +
        std::sqrt(std::max(0.0, kPbv.two_ddq_dec_rad_s2[k] * (kPbv.q_max_rad[k] - q[i])));
    const double lo =
        kPbv.offset_rad_s[k] -
        std::sqrt(std::max(0.0, kPbv.two_ddq_dec_rad_s2[k] * (q[i] - kPbv.q_min_rad[k])));
    upper[i] = std::max(0.0, std::min(kFr3DqMax[k], std::max(0.0, up)) - kFr3PbvTolerance_rad_s);
    lower[i] = std::min(0.0, std::max(-kFr3DqMax[k], std::min(0.0, lo)) + kFr3PbvTolerance_rad_s);
  }
}

Fr3Model::Fr3Model(const InstrumentConfig& instrument)
    : shaft_length_m_(instrument.shaft_length_m),
      R_ES_(Eigen::AngleAxisd(instrument.mount_roll_rad, Vec3::UnitZ()).toRotationMatrix()) {
  for (std::size_t i = 0; i < kFr3Dh.size(); ++i) {
    cos_alpha_[i] = std::cos(kFr3Dh[i].alpha_rad);
    sin_alpha_[i] = std::sin(kFr3Dh[i].alpha_rad);
  }
}

void Fr3Model::forward(const Fr3Vector& q, Fr3Frames& out) const {
  Mat3 R = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  for (int i = 0; i < kFr3Joints; ++i) {
    const DhRow& row = kFr3Dh[static_cast<std::size_t>(i)];
    // RotX(alpha) · TransX(a): p += R·(a,0,0); R = R·RotX(alpha).
    p += R.col(0) * row.a_m;
    const double ca = cos_alpha_[static_cast<std::size_t>(i)];
    const double sa = sin_alpha_[static_cast<std::size_t>(i)];
    Mat3 Rx;
    Rx << 1, 0, 0, 0, ca, -sa, 0, sa, ca;
    R = R * Rx;
    // RotZ(q) · TransZ(d).
    const double cq = std::cos(q[i]), sq = std::sin(q[i]);
    Mat3 Rz;
    Rz << cq, -sq, 0, sq, cq, 0, 0, 0, 1;
    R = R * Rz;
    p += R.col(2) * row.d_m;
    Pose& X = out.X_FJ[static_cast<std::size_t>(i)];
    X.linear() = R;
    X.translation() = p;
    X.makeAffine();
  }
  p += R.col(2) * kFr3FlangeD_m;
  out.X_FE.linear() = R;
  out.X_FE.translation() = p;
  out.X_FE.makeAffine();
  out.p_FI = p + R.col(2) * shaft_length_m_;
}

void Fr3Model::flange_jacobian(const Fr3Frames& frames, Fr3Jacobian& J) {
  const Vec3 p_E = frames.X_FE.translation();
  for (int i = 0; i < kFr3Joints; ++i) {
    const Pose& X = frames.X_FJ[static_cast<std::size_t>(i)];
    const Vec3 z = X.linear().col(2);
    J.block<3, 1>(0, i) = z.cross(p_E - X.translation());
    J.block<3, 1>(3, i) = z;
  }
}

}  // namespace openmaster::follower
