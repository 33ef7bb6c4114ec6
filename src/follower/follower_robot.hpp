#pragma once
// The follower arm as the RCM controller sees it: an FR3 (7 joints) commanded by joint position
// and velocity at 1 kHz. Implemented by the simulated follower (src/sim/follower_*) and, on
// hardware, by a libfranka-side adapter. No MuJoCo or vendor types here.

#include <Eigen/Core>
#include <cstdint>

namespace openmaster::follower {

inline constexpr int kFr3Joints = 7;
using Fr3Vector = Eigen::Matrix<double, kFr3Joints, 1>;

struct FollowerFeedback {
  int64_t stamp_ns = -1;                   // follower clock when measured, ns (−1: none yet)
  Fr3Vector q_rad = Fr3Vector::Zero();     // measured joint positions, rad
  Fr3Vector qd_rad_s = Fr3Vector::Zero();  // measured joint velocities, rad/s
  bool fault = false;                      // robot reports a fault / reflex
};

class FollowerRobot {
 public:
  virtual ~FollowerRobot() = default;
  [[nodiscard]] virtual bool read(FollowerFeedback& out) noexcept = 0;
  // One 1-kHz joint command: desired position (rad) and velocity feed-forward (rad/s).
  [[nodiscard]] virtual bool write(const Fr3Vector& q_cmd_rad,
                                   const Fr3Vector& qd_cmd_rad_s) noexcept = 0;
};

}  // namespace openmaster::follower
