#include "openmaster/follower_side.hpp"

#include <fmt/core.h>
#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cstring>

namespace openmaster::app {

follower::FollowerConfig follower_config_for_world(follower::FollowerConfig f,
                                                   sim::FollowerWorld& world) {
  f.instrument.shaft_length_m = world.config().instrument.shaft_length_m;
  for (int a = 0; a < 2; ++a) {
    follower::ArmConfig& arm = a == 0 ? f.right : f.left;
    const sim::FollowerTruth t = world.truth(a);
    for (int i = 0; i < 3; ++i) arm.trocar_F_m[static_cast<std::size_t>(i)] = t.p_FP[i];
    // Port frame: z along the shaft (flange → tip, into the body) at the start posture.
    const Eigen::Vector3d z = t.shaft_axis_F.normalized();
    Eigen::Vector3d x = Eigen::Vector3d::UnitX() - z.dot(Eigen::Vector3d::UnitX()) * z;
    if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitY() - z.dot(Eigen::Vector3d::UnitY()) * z;
    x.normalize();
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = z.cross(x);
    R.col(2) = z;
    const Eigen::Quaterniond q(R);
    arm.port_F_xyzw = {q.x(), q.y(), q.z(), q.w()};
    const auto& q0 = world.start_q(a);
    for (int i = 0; i < 7; ++i) arm.q_home_rad[static_cast<std::size_t>(i)] = q0[i];
    arm.depth_max_m = std::min(arm.depth_max_m, f.instrument.shaft_length_m - 0.08);
    for (int i = 0; i < 3; ++i) {
      arm.workspace_min_F_m[static_cast<std::size_t>(i)] = t.p_FI[i] - 0.10;
      arm.workspace_max_F_m[static_cast<std::size_t>(i)] = t.p_FI[i] + 0.10;
    }
    // A = R_FS: console world axes are taken parallel to the platform's scene axes.
    const Eigen::Matrix3d A = world.X_SF(a).linear().transpose();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) arm.alignment_F_W[static_cast<std::size_t>(3 * r + c)] = A(r, c);
    }
  }
  return f;
}

bool set_realtime_priority(const char* who, int priority) {
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    fmt::print(stderr, "{}: SCHED_FIFO {} refused ({}); running time-shared\n", who, priority,
               std::strerror(rc));
    return false;
  }
  return true;
}

}  // namespace openmaster::app
