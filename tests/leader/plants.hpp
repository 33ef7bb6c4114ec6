#pragma once
// Small analytic plants for the leader tests.

#include <Eigen/Dense>
#include <cmath>

#include "devices/leader_arm.hpp"
#include "devices/wrist_motor.hpp"
#include "leader/arm_controller.hpp"

namespace openmaster::leader::test {

// A 6-joint arm whose joints 2 and 3 form a planar 2-link pendulum (point masses m1, m2 at the
// link ends, angles measured from the horizontal); joints 1, 4, 5, 6 are free rotors of inertia
// I_r without gravity. Exact dynamics: M(q) q̈ + c(q, q̇) + g(q) = τ.
struct PendulumArm {
  double m1 = 1.2, m2 = 0.8, l1 = 0.28, l2 = 0.25, g0 = 9.81, I_r = 0.01;
  devices::ArmVector q{}, qd{};

  [[nodiscard]] devices::ArmVector gravity(const devices::ArmVector& x) const {
    devices::ArmVector g{};
    g[1] = (m1 + m2) * g0 * l1 * std::cos(x[1]) + m2 * g0 * l2 * std::cos(x[1] + x[2]);
    g[2] = m2 * g0 * l2 * std::cos(x[1] + x[2]);
    return g;
  }
  // Joint accelerations under joint torques tau.
  [[nodiscard]] devices::ArmVector accel(const devices::ArmVector& tau) const {
    devices::ArmVector a{};
    const auto g = gravity(q);
    for (int j : {0, 3, 4, 5})
      a[static_cast<std::size_t>(j)] = tau[static_cast<std::size_t>(j)] / I_r;
    const double c3 = std::cos(q[2]), s3 = std::sin(q[2]);
    Eigen::Matrix2d M;
    M(0, 0) = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2 * m2 * l1 * l2 * c3;
    M(0, 1) = M(1, 0) = m2 * l2 * l2 + m2 * l1 * l2 * c3;
    M(1, 1) = m2 * l2 * l2;
    const Eigen::Vector2d c(-m2 * l1 * l2 * s3 * (2 * qd[1] * qd[2] + qd[2] * qd[2]),
                            m2 * l1 * l2 * s3 * qd[1] * qd[1]);
    const Eigen::Vector2d rhs = Eigen::Vector2d(tau[1] - g[1], tau[2] - g[2]) - c;
    const Eigen::Vector2d x = M.ldlt().solve(rhs);
    a[1] = x[0];
    a[2] = x[1];
    return a;
  }
  [[nodiscard]] double kinetic_energy() const {
    const double c3 = std::cos(q[2]);
    Eigen::Matrix2d M;
    M(0, 0) = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2 * m2 * l1 * l2 * c3;
    M(0, 1) = M(1, 0) = m2 * l2 * l2 + m2 * l1 * l2 * c3;
    M(1, 1) = m2 * l2 * l2;
    const Eigen::Vector2d v(qd[1], qd[2]);
    double e = 0.5 * v.dot(M * v);
    for (int j : {0, 3, 4, 5})
      e += 0.5 * I_r * qd[static_cast<std::size_t>(j)] * qd[static_cast<std::size_t>(j)];
    return e;
  }
  // The drive's MIT law on the true state.
  [[nodiscard]] devices::ArmVector drive_torque(const devices::MitCommand& cmd) const {
    devices::ArmVector tau{};
    for (std::size_t i = 0; i < tau.size(); ++i) {
      tau[i] = cmd.kp[i] * (cmd.p_des_rad[i] - q[i]) + cmd.kd[i] * (cmd.v_des_rad_s[i] - qd[i]) +
               cmd.tau_ff_nm[i];
    }
    return tau;
  }
  // Semi-implicit Euler step under a held command.
  void step(const devices::MitCommand& cmd, double dt) {
    const auto a = accel(drive_torque(cmd));
    for (std::size_t i = 0; i < q.size(); ++i) {
      qd[i] += a[i] * dt;
      q[i] += qd[i] * dt;
    }
  }
  [[nodiscard]] devices::ArmFeedback feedback(int64_t stamp_ns) const {
    devices::ArmFeedback fb;
    fb.stamp_ns = stamp_ns;
    fb.q_rad = q;
    fb.qd_rad_s = qd;
    fb.status_bits = devices::arm_status::kEnabled;
    return fb;
  }
};

// The plant's own gravity as the controller's model (the "true model").
class PendulumGravity final : public ArmGravity {
 public:
  explicit PendulumGravity(const PendulumArm& arm) : arm_(arm) {}
  bool gravity(const ConsoleVector& q, devices::ArmVector& g) noexcept override {
    devices::ArmVector x{};
    for (int j = 0; j < 6; ++j) x[static_cast<std::size_t>(j)] = q[j];
    g = arm_.gravity(x);
    return true;
  }

 private:
  const PendulumArm& arm_;
};

// One direct-drive wrist axis: inertia, Coulomb friction with break-away (stiction), a gravity
// torque, the drive delivering `ratio` × commanded current, K_t, and an operator torque input.
struct WristAxisPlant {
  double inertia = 2e-4;      // kg·m²
  double kt = 0.0613;         // N·m/A
  double ratio = 0.631;       // true / commanded current
  double stiction_nm = 0.03;  // break-away friction torque, N·m
  double coulomb_nm = 0.025;  // kinetic friction, N·m
  double viscous = 2e-4;      // N·m·s/rad
  double gravity_nm = 0.005;  // constant gravity torque on the axis, N·m
  double angle = 0.0, velocity = 0.0;
  double true_current = 0.0;

  void step(double command_a, double operator_nm, double dt) {
    true_current = ratio * command_a;
    const double drive = kt * true_current + operator_nm - gravity_nm;
    if (velocity == 0.0 && std::abs(drive) <= stiction_nm) return;  // stuck
    const double dir = velocity != 0.0 ? (velocity > 0 ? 1.0 : -1.0) : (drive > 0 ? 1.0 : -1.0);
    const double acc = (drive - dir * coulomb_nm - viscous * velocity) / inertia;
    const double v_new = velocity + acc * dt;
    if (velocity != 0.0 && (v_new > 0) != (velocity > 0) && std::abs(drive) <= stiction_nm) {
      velocity = 0.0;  // friction stops it
    } else {
      velocity = v_new;
    }
    angle += velocity * dt;
  }
  [[nodiscard]] devices::WristFeedback feedback(int64_t stamp_ns) const {
    devices::WristFeedback fb;
    fb.stamp_ns = stamp_ns;
    fb.angle_rad = angle;
    fb.velocity_rad_s = velocity;
    fb.current_a = true_current;
    fb.temperature_c = std::numeric_limits<double>::quiet_NaN();
    return fb;
  }
};

}  // namespace openmaster::leader::test
