#include "calibration/arm_gravity.hpp"

#include <fmt/core.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace openmaster::calibration {

std::vector<devices::ArmVector> arm_gravity_postures(const devices::ArmVector& centre,
                                                     const ArmGravityOptions& o) {
  std::vector<devices::ArmVector> p;
  for (int k = 0; k < o.postures; ++k) {
    devices::ArmVector q = centre;
    for (std::size_t j = 0; j < 6; ++j) {
      // Deterministic, well spread offsets (different frequency per joint).
      q[j] += o.spread_rad * std::sin(2.39996 * (k + 1) * (static_cast<double>(j) + 1.0) + 0.7);
    }
    p.push_back(q);
  }
  return p;
}

namespace {

struct Sample {
  devices::ArmVector q, tau, v;
  std::array<double, 2> q_w;
};

double min_jerk(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
}

std::string joints_text(const devices::ArmVector& q) {
  return fmt::format("J1..J6 = {:+.3f} {:+.3f} {:+.3f} {:+.3f} {:+.3f} {:+.3f} rad", q[0], q[1],
                     q[2], q[3], q[4], q[5]);
}

// Runs the session until the arm has been still (every |q̇_j| < o.still_velocity_rad_s) for
// o.still_s and, when `target` is given, within o.guided_tolerance_rad of it; at most wait_s.
// Returns "" when it was, else what was not (the joint and by how much).
std::string wait_still(Session& s, const ArmGravityOptions& o, const devices::ArmVector* target,
                       double wait_s) {
  const double dt = s.rig().period_s;
  double still_for = 0.0;
  std::string why;
  for (double t = 0.0; t < wait_s; t += dt) {
    why.clear();
    const auto& fb = s.arm();
    for (std::size_t j = 0; j < 6 && why.empty(); ++j) {
      if (target != nullptr && std::abs(fb.q_rad[j] - (*target)[j]) > o.guided_tolerance_rad) {
        why = fmt::format("J{} is {:+.3f} rad from its target (within ±{:.3g} rad needed)", j + 1,
                          fb.q_rad[j] - (*target)[j], o.guided_tolerance_rad);
      } else if (std::abs(fb.qd_rad_s[j]) >= o.still_velocity_rad_s) {
        why =
            fmt::format("J{} still moves at {:+.3f} rad/s (below {:.2f} rad/s for {:.1f} s needed)",
                        j + 1, fb.qd_rad_s[j], o.still_velocity_rad_s, o.still_s);
      }
    }
    still_for = why.empty() ? still_for + dt : 0.0;
    if (still_for >= o.still_s) return "";
    s.step();
  }
  return why;
}

// Guided: asks the person to take the arm where it is (it is held until then), then to bring the
// floating arm to `target` and hold it still there, as often as o.guided_attempts; returns the
// posture reached (still, within tolerance). Aborts otherwise.
devices::ArmVector guide_to(Session& s, const ArmGravityOptions& o,
                            const devices::ArmVector& target, const std::string& what) {
  s.ask(
      {Action::kGuideArm, -1, 0.0,
       fmt::format("{}: take the arm by its links and hold it where it is. Press Enter: it is then "
                   "light in your hands (gravity compensated and damped, not held)",
                   what),
       s.arm().q_rad, true});
  s.float_arm();
  s.step();  // the float is commanded before the person moves the arm
  std::string why;
  for (int attempt = 1; attempt <= o.guided_attempts; ++attempt) {
    s.ask({Action::kGuideArm, -1, 0.0,
           fmt::format("{}: bring the arm to {} (each joint within ±{:.3g} rad) and hold it still "
                       "there, then press Enter{}",
                       what, joints_text(target), o.guided_tolerance_rad,
                       why.empty() ? "" : fmt::format(" (not yet: {})", why)),
           target, true});
    why = wait_still(s, o, &target, o.still_wait_s);
    if (why.empty()) return s.arm().q_rad;
  }
  throw Aborted(fmt::format("arm-gravity: {} not reached after {} attempts: {}", what,
                            o.guided_attempts, why));
}

// The Eq. 1 least squares per joint over the sweeps' samples (see the header), into r.
void fit_eq1(Session& s, const ArmGravityOptions& o, const std::vector<Sample>& samples,
             ArmGravityResult& r) {
  std::vector<devices::ArmVector> g(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i)
    g[i] = s.model_gravity(samples[i].q, samples[i].q_w, false);
  const auto n = static_cast<Eigen::Index>(samples.size());
  for (std::size_t j = 0; j < 6; ++j) {
    double gmin = 1e9, gmax = -1e9;
    for (const auto& gi : g) {
      gmin = std::min(gmin, gi[j]);
      gmax = std::max(gmax, gi[j]);
    }
    const bool with_scale = (gmax - gmin) >= o.min_gravity_range_nm;
    r.scale_identified[j] = with_scale;
    const int p = with_scale ? 4 : 3;
    Eigen::MatrixXd X(n, p);
    Eigen::VectorXd y(n);
    const double S_fixed = s.config().arm.gravity_scale[j];
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto& sm = samples[static_cast<std::size_t>(i)];
      const double gi = g[static_cast<std::size_t>(i)][j];
      int c = 0;
      if (with_scale) X(i, c++) = gi;
      X(i, c++) = 1.0;
      X(i, c++) = sm.v[j] > 0 ? 1.0 : -1.0;
      X(i, c++) = sm.v[j];
      y[i] = sm.tau[j] - (with_scale ? 0.0 : S_fixed * gi);
    }
    const Eigen::MatrixXd XtX = X.transpose() * X;
    const Eigen::VectorXd beta = XtX.ldlt().solve(X.transpose() * y);
    const Eigen::VectorXd res = y - X * beta;
    const double sigma2 = res.squaredNorm() / static_cast<double>(std::max<Eigen::Index>(1, n - p));
    const Eigen::MatrixXd cov = sigma2 * XtX.inverse();
    int c = 0;
    if (with_scale) {
      r.S_g[j] = beta[c];
      r.S_g_sigma[j] = std::sqrt(cov(c, c));
      ++c;
    } else {
      r.S_g[j] = S_fixed;
    }
    r.tau_b_nm[j] = beta[c];
    r.tau_b_sigma_nm[j] = std::sqrt(cov(c, c));
    ++c;
    r.friction_nm[j] = beta[c++];
    r.viscous_nms[j] = beta[c++];
    r.rms_residual_nm[j] = std::sqrt(res.squaredNorm() / static_cast<double>(n));
    // B is host-side stabilisation, not a property identified by a slow sweep (the viscous
    // term b mixes drive damping with stick-slip of the sweep): suggest the configured value.
    r.suggested_B[j] = s.config().arm.damping_nm_s_per_rad[j];
  }
}

}  // namespace

ArmGravityResult calibrate_arm_gravity(Session& s, const ArmGravityOptions& o) {
  if (!s.has_arm()) throw std::invalid_argument("arm-gravity: no arm device");
  if (o.postures < 3) throw std::invalid_argument("arm-gravity: need at least 3 postures");
  if (!(o.sweep_speed_rad_s > 0.0) ||
      2.0 * o.sweep_speed_rad_s > s.limits().arm_velocity_limit_rad_s) {
    throw std::invalid_argument(fmt::format(
        "arm-gravity: sweep speed {:.3f} rad/s (return at twice it) outside the velocity limit",
        o.sweep_speed_rad_s));
  }
  if (!(o.sweep_rad > 0.0) || !(o.spread_rad >= 0.0) || !(o.move_s > 0.0)) {
    throw std::invalid_argument("arm-gravity: sweep_rad, move_s must be > 0, spread_rad >= 0");
  }
  const devices::ArmVector centre = s.arm().q_rad;
  const auto postures = arm_gravity_postures(centre, o);
  // Validate every point of every sweep before anything moves.
  for (std::size_t k = 0; k < postures.size(); ++k) {
    for (double d : {-o.sweep_rad, o.sweep_rad}) {
      devices::ArmVector q = postures[k];
      for (double& x : q) x += d;
      if (!s.within_joint_limits(q)) {
        throw std::invalid_argument(fmt::format(
            "arm-gravity: posture {} (±{:.2f} rad sweep) leaves the joint limits; start from a "
            "posture further inside the workspace or reduce spread_rad",
            k + 1, o.sweep_rad));
      }
    }
  }
  if (!o.guided) {
    s.ask({Action::kReleaseAll, -1, 0.0,
           s.rig().hardware
               ? fmt::format("Let go of the handle and keep clear of the arm: it will move slowly "
                             "through {} postures (Ctrl-C stops it). Press Enter to start",
                             postures.size())
               : "release the handle"});
  }
  const double dt = s.rig().period_s;
  s.hold_wrist(true);  // the wrist's gravity can exceed its friction in other arm postures
  std::vector<Sample> samples;
  int late_skipped = 0;
  double skip_until_s = -1.0;
  devices::ArmVector q_cmd = s.arm().q_rad;
  devices::ArmVector zero{};
  auto move = [&](const devices::ArmVector& to) {
    const devices::ArmVector from = q_cmd;
    // Minimum-jerk peak speed is 1.875·Δ/T: keep it at half the velocity limit.
    double dmax = 0.0;
    for (std::size_t j = 0; j < 6; ++j) dmax = std::max(dmax, std::abs(to[j] - from[j]));
    const double T = std::max(o.move_s, 1.875 * dmax / (0.5 * s.limits().arm_velocity_limit_rad_s));
    const auto n = static_cast<int>(std::ceil(T / dt));
    for (int i = 1; i <= n; ++i) {
      const double a = min_jerk(static_cast<double>(i) / n);
      for (std::size_t j = 0; j < 6; ++j) q_cmd[j] = from[j] + a * (to[j] - from[j]);
      s.track_arm(q_cmd, zero, o.kp_nm_per_rad, o.kd_nm_s_per_rad);
      s.step();
    }
  };
  auto sweep = [&](double dir, double speed) {
    const double duration = 2.0 * o.sweep_rad / speed;
    const auto n = static_cast<int>(std::ceil(duration / dt));
    devices::ArmVector v{};
    v.fill(dir * speed);
    for (int i = 0; i < n; ++i) {
      for (std::size_t j = 0; j < 6; ++j) q_cmd[j] += v[j] * dt;
      s.track_arm(q_cmd, v, o.kp_nm_per_rad, o.kd_nm_s_per_rad);
      const devices::ArmVector q_fb = s.arm().q_rad;
      const auto q_w = s.wrist_q();
      s.step();
      if (static_cast<double>(s.last_step_ns()) > 1.5e9 * dt) {
        skip_until_s = s.time_s() + o.late_skip_s;
      }
      if (i * dt < o.settle_s) continue;
      if (s.time_s() < skip_until_s) {
        ++late_skipped;
        continue;
      }
      samples.push_back({q_fb, s.arm_command_nm(), v, q_w});
    }
  };
  int k = 0;
  std::vector<devices::ArmVector> reached;
  for (const auto& target : postures) {
    ++k;
    devices::ArmVector p = target;
    if (o.guided) {
      p = guide_to(s, o, target, fmt::format("Posture {}/{}", k, postures.size()));
      for (double d : {-o.sweep_rad, o.sweep_rad}) {
        devices::ArmVector q = p;
        for (double& x : q) x += d;
        if (!s.within_joint_limits(q)) {
          throw Aborted(
              fmt::format("arm-gravity: the sweep of ±{:.2f} rad around the posture "
                          "reached ({}) leaves the joint limits",
                          o.sweep_rad, joints_text(p)));
        }
      }
      q_cmd = p;
      s.hold_arm(p);
      s.run_for(0.2);  // the hold takes over while the person still has the arm
      s.ask({Action::kReleaseAll, -1, 0.0,
             fmt::format("Posture {}/{}: the arm is held there. Let go of it and keep clear: it "
                         "sweeps ±{:.2f} rad around it (Ctrl-C stops it). Press Enter",
                         k, postures.size(), o.sweep_rad),
             p, true});
      const std::string why = wait_still(s, o, nullptr, o.still_wait_s);
      if (!why.empty()) {
        throw Aborted(
            fmt::format("arm-gravity: the arm did not come to rest at posture {} once "
                        "released: {}",
                        k, why));
      }
    }
    reached.push_back(p);
    devices::ArmVector start = p;
    for (double& x : start) x -= o.sweep_rad;
    move(start);
    // Four passes (+ω, −ω, +2ω, −2ω): friction sign and velocity are then independent.
    sweep(+1.0, o.sweep_speed_rad_s);
    sweep(-1.0, o.sweep_speed_rad_s);
    sweep(+1.0, 2.0 * o.sweep_speed_rad_s);
    sweep(-1.0, 2.0 * o.sweep_speed_rad_s);
    s.progress(
        fmt::format("  posture {}/{} swept ({} samples)", k, postures.size(), samples.size()));
  }
  if (o.guided) {
    move(reached.back());
    (void)guide_to(s, o, centre, "Last: back to the start posture");
  } else {
    move(centre);
    s.hold_arm(centre);
    s.run_for(0.2);
  }
  s.hold_wrist(false);

  ArmGravityResult r;
  r.samples = static_cast<int>(samples.size());
  r.late_skipped = late_skipped;
  r.postures = static_cast<int>(postures.size());
  fit_eq1(s, o, samples, r);
  return r;
}

void ArmGravityResult::apply(leader::LeaderConfig& c) const {
  c.arm.gravity_scale = S_g;
  c.arm.bias_torque_nm = tau_b_nm;
}

std::string ArmGravityResult::summary() const {
  std::string s =
      fmt::format("{} postures, {} samples ({} skipped after late cycles). Eq. (1) per joint:\n",
                  postures, samples, late_skipped);
  s += "  joint   S_g             tau_b (N·m)       friction  viscous  rms resid  suggested B\n";
  for (std::size_t j = 0; j < 6; ++j) {
    s += fmt::format(
        "  J{}    {:5.3f} ± {:5.3f}{}  {:+6.3f} ± {:5.3f}   {:6.3f}    {:+6.3f}   {:6.3f}     "
        "{:.3f}\n",
        j + 1, S_g[j], S_g_sigma[j], scale_identified[j] ? " " : "*", tau_b_nm[j],
        tau_b_sigma_nm[j], friction_nm[j], viscous_nms[j], rms_residual_nm[j], suggested_B[j]);
  }
  s += "  (* no gravity variation on this joint: S_g kept, only tau_b fitted)\n";
  s += "S_g and tau_b are written; B is a suggestion (the written config keeps its B).\n";
  return s;
}

std::string ArmGravityResult::json() const {
  auto arr = [](const devices::ArmVector& a) {
    return fmt::format("[{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}]", a[0], a[1], a[2], a[3], a[4],
                       a[5]);
  };
  return fmt::format(
      R"({{"step":"arm-gravity","postures":{},"samples":{},"late_skipped":{},"S_g":{},"S_g_sigma":{},"tau_b_nm":{},"tau_b_sigma_nm":{},"friction_nm":{},"viscous_nms":{},"suggested_B":{},"rms_residual_nm":{}}})",
      postures, samples, late_skipped, arr(S_g), arr(S_g_sigma), arr(tau_b_nm), arr(tau_b_sigma_nm),
      arr(friction_nm), arr(viscous_nms), arr(suggested_B), arr(rms_residual_nm));
}

}  // namespace openmaster::calibration
