#include "sim/operator_model.hpp"

#include <algorithm>
#include <cmath>

#include "core/config.hpp"
#include "core/units.hpp"

namespace openmaster::sim {
namespace {

double min_jerk(double tau) {
  tau = std::clamp(tau, 0.0, 1.0);
  return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
}

double smoothstep_envelope(double t, double ramp) {
  if (ramp <= 0.0) return 1.0;
  return min_jerk(t / ramp);
}

core::Vec3 clamp_norm(const core::Vec3& v, double max_norm) {
  const double n = v.norm();
  return n > max_norm ? core::Vec3(v * (max_norm / n)) : v;
}

}  // namespace

OperatorModel::OperatorModel(LeaderWorld& world, const OperatorConfig& config)
    : world_(world), config_(config) {
  const core::Vec3 dir(config.line_direction[0], config.line_direction[1],
                       config.line_direction[2]);
  if (dir.norm() < 1e-9) throw core::ConfigError("operator: line_direction must be nonzero");
  line_dir_ = dir.normalized();
  if (!(config.recentre_min_m > 0.0 && config.recentre_max_m >= config.recentre_min_m)) {
    throw core::ConfigError("operator: need 0 < recentre_min_m <= recentre_max_m");
  }
  if (!(config.reengage_fraction > 0.05 && config.reengage_fraction < 1.0)) {
    throw core::ConfigError("operator: reengage_fraction must be in (0.05, 1), got " +
                            std::to_string(config.reengage_fraction));
  }
  if (!(config.hand_speed_m_s > 0.0) || !(config.duration_s > 0.0)) {
    throw core::ConfigError("operator: hand_speed_m_s and duration_s must be > 0");
  }
  if (!(config.instrument_radius_m > 0.0)) {
    throw core::ConfigError("operator: instrument_radius_m must be > 0, got " +
                            std::to_string(config.instrument_radius_m));
  }
  Rng rng(config.seed);
  for (int a = 0; a < kRigArms; ++a) {
    Rng arm_rng = rng.split(static_cast<uint64_t>(a));
    build_plan(a, arm_rng);
  }
  for (auto& t : truth_) t = OperatorTruth{};
}

void OperatorModel::build_plan(int arm, Rng& rng) {
  Plan& p = plans_[static_cast<std::size_t>(arm)];
  const double w_twist = core::kTwoPi / config_.twist_period_s;
  switch (config_.script) {
    case OperatorScript::kHold:
      if (config_.hold_twist_interval_s > 0.0) {
        double roll = 0.0;
        for (double t = config_.hold_twist_interval_s; t < config_.duration_s;
             t += config_.hold_twist_interval_s) {
          const double next =
              (roll > 0.0 ? -1.0 : 1.0) * config_.hold_twist_rad * rng.uniform(0.5, 1.0);
          p.moves.push_back(
              {t, t + config_.hold_twist_s, core::Vec3::Zero(), core::Vec3::Zero(), roll, next});
          roll = next;
        }
      }
      break;
    case OperatorScript::kLine:
      p.sines.push_back(
          {config_.line_amplitude_m * line_dir_, core::kTwoPi / config_.line_period_s, 0.0});
      break;
    case OperatorScript::kCircle: {
      const double w = core::kTwoPi / config_.circle_period_s;
      const double r = config_.circle_radius_m;
      // x = r·(cos ωt − 1), y = r·sin ωt: starts at the anchor.
      p.sines.push_back({core::Vec3(r, 0, 0), w, core::kPi / 2.0});
      p.sines.push_back({core::Vec3(0, r, 0), w, 0.0});
      break;
    }
    case OperatorScript::kFree:
      for (int axis = 0; axis < 3; ++axis) {
        for (int k = 0; k < 3; ++k) {
          core::Vec3 amp = core::Vec3::Zero();
          amp[axis] = config_.free_amplitude_m / 3.0 * rng.uniform(0.6, 1.4);
          const double f = rng.uniform(0.25, 1.0) * config_.free_max_frequency_hz;
          p.sines.push_back({amp, core::kTwoPi * f, rng.uniform(0.0, core::kTwoPi)});
        }
      }
      break;
    case OperatorScript::kClutchTrials:
      build_clutch_trials(arm, p, rng);
      break;
    case OperatorScript::kProcedure:
      build_procedure(arm, p, rng);
      break;
  }
  const bool bench = config_.script == OperatorScript::kLine ||
                     config_.script == OperatorScript::kCircle ||
                     config_.script == OperatorScript::kFree;
  if (bench) {
    p.roll_amplitude = config_.twist_amplitude_rad;
    p.roll_omega = w_twist;
    if (config_.bench_grip_period_s > 0.0)
      p.grip_omega = core::kTwoPi / config_.bench_grip_period_s;
  }
  if (p.pedal.empty()) p.pedal.push_back({config_.pedal_press_at_s, true});
}

void OperatorModel::build_clutch_trials(int arm, Plan& p, Rng& rng) {
  p.pedal.push_back({config_.pedal_press_at_s, true});
  const double rho = config_.reengage_fraction;
  const double s_rho = min_jerk(rho);
  double t = config_.pedal_press_at_s + 1.0;
  const int n = std::max(1, config_.clutch_trials);
  for (int k = 0; k < n; ++k) {
    const double frac = n == 1 ? 0.5 : static_cast<double>(k) / (n - 1);
    const double span = config_.recentre_max_m - config_.recentre_min_m;
    const double d =
        std::clamp(config_.recentre_min_m + frac * span + rng.uniform(-0.05, 0.05) * span,
                   config_.recentre_min_m, config_.recentre_max_m);
    const double D = d / s_rho;  // whole re-centring move; d is covered at the pedal press
    const double ang = k * core::kPi / 2.0 + rng.uniform(-0.3, 0.3);
    const core::Vec3 u(std::cos(ang), std::sin(ang), 0.0);
    // Engaged move out, rest, release, pause, re-centre (press while still moving), rest.
    p.moves.push_back({t, t + config_.engaged_move_s, core::Vec3::Zero(), D * u, 0.0, 0.0});
    t += config_.engaged_move_s + 0.4;
    const double release = t;
    p.pedal.push_back({release, false});
    t += 0.3;
    p.moves.push_back({t, t + config_.recentre_s, D * u, core::Vec3::Zero(), 0.0, 0.0});
    const double engage = t + rho * config_.recentre_s;
    p.pedal.push_back({engage, true});
    recentres_.push_back({arm, release, engage, d});
    t += config_.recentre_s + 1.0;
  }
  config_.duration_s = std::max(config_.duration_s, t);
}

void OperatorModel::build_procedure(int arm, Plan& p, Rng& rng) {
  p.pedal.push_back({config_.pedal_press_at_s, true});
  const double rho = config_.reengage_fraction;
  const double s_rho = min_jerk(rho);
  const double R = config_.workspace_radius_m;
  const double B = config_.instrument_radius_m;
  const double end = config_.duration_s;
  double t = config_.pedal_press_at_s + 0.5;
  core::Vec3 pos = core::Vec3::Zero();  // hand offset from its start, m
  // Instrument offset from its start, in hand metres (the follower moves it by scale × this):
  // the sum of the hand's engaged displacements. Kept within B so long sessions do not drift.
  core::Vec3 instr = core::Vec3::Zero();
  double roll = 0.0;
  const double mean_phase_s = 60.0 / std::max(config_.clutch_rate_per_min, 1e-3);
  // Largest s in [0, 1] with |x + s·d| <= B (|x| <= B): how much of an engaged displacement d
  // the instrument bound allows.
  auto allowed = [B](const core::Vec3& x, const core::Vec3& d) {
    if ((x + d).norm() <= B) return 1.0;
    if (d.squaredNorm() < 1e-18) return 0.0;
    const double a = d.squaredNorm(), b = x.dot(d), c = x.squaredNorm() - B * B;
    return std::clamp((-b + std::sqrt(std::max(0.0, b * b - a * c))) / a, 0.0, 1.0);
  };
  while (t < end - 3.0) {
    // Engaged phase: point-to-point moves with wrist rolls.
    // Engaged time between releases: mean_phase_s minus the release/re-centre overhead.
    const double phase_end = t + std::max(2.0, mean_phase_s * rng.uniform(0.5, 1.5) - 2.0);
    while (t < std::min(phase_end, end - 3.0)) {
      core::Vec3 dir(rng.normal(), rng.normal(), 0.5 * rng.normal());
      dir.normalize();
      // Past half the bound the operator works back toward where the instrument started: the
      // direction blends toward −instr, fully at the bound.
      const double far = std::clamp(2.0 * instr.norm() / B - 1.0, 0.0, 1.0);
      if (far > 0.0) {
        const core::Vec3 back = -instr.normalized();
        dir = (1.0 - far) * dir + far * back;
        dir = dir.norm() > 1e-9 ? core::Vec3(dir.normalized()) : back;
      }
      core::Vec3 target = pos + rng.uniform(0.01, 0.05) * dir;
      if (target.norm() > 2.0 * R) target *= 2.0 * R / target.norm();
      target = pos + allowed(instr, target - pos) * (target - pos);
      const double new_roll = rng.uniform(-config_.roll_amplitude_rad, config_.roll_amplitude_rad);
      const double T = std::max(0.4, (target - pos).norm() / config_.hand_speed_m_s);
      p.moves.push_back({t, t + T, pos, target, roll, new_roll});
      instr += target - pos;
      pos = target;
      roll = new_roll;
      t += T + rng.uniform(0.0, 0.8);
    }
    if (t >= end - 3.0) break;
    // Clutch: release, re-centre toward the workspace centre, press while still moving.
    double d = std::clamp(config_.recentre_median_m * std::exp(0.5 * rng.normal()), 0.01,
                          3.0 * config_.recentre_median_m);
    core::Vec3 dir = pos.norm() > 0.01 ? core::Vec3(-pos.normalized())
                                       : core::Vec3(rng.normal(), rng.normal(), 0.0).normalized();
    double D = d / s_rho;
    // The move's last (1 − s_rho)·D happens engaged and moves the instrument: shorten the
    // re-centring where that would take the instrument out of its bound.
    const double keep = allowed(instr, (1.0 - s_rho) * D * dir);
    D *= keep;
    d *= keep;
    const double release = t;
    p.pedal.push_back({release, false});
    t += 0.25;
    const double T = std::max(0.6, D / (1.5 * config_.hand_speed_m_s));
    p.moves.push_back({t, t + T, pos, pos + D * dir, roll, roll});
    const double engage = t + rho * T;
    p.pedal.push_back({engage, true});
    recentres_.push_back({arm, release, engage, d});
    instr += (1.0 - s_rho) * D * dir;
    pos += D * dir;
    t += T + 0.5;
  }
  // Grip movements (Poisson).
  const double grip_rate_s = config_.grip_rate_per_min / 60.0;
  double tg = config_.pedal_press_at_s + 1.0;
  while (grip_rate_s > 0.0) {
    tg += -std::log(1.0 - rng.uniform()) / grip_rate_s;
    if (tg > end - 2.0) break;
    const double closed = rng.uniform(0.5, 1.0) * config_.lever_travel_deg;
    const double hold = rng.uniform(0.3, 2.0);
    p.lever.push_back({tg, tg + 0.25, 0.0, closed});
    p.lever.push_back({tg + 0.25 + hold, tg + 0.55 + hold, closed, 0.0});
    tg += 0.6 + hold;
  }
}

void OperatorModel::offset(int arm, double t, core::Vec3& dp, double& roll, double& yaw) const {
  const Plan& p = plans_[static_cast<std::size_t>(arm)];
  const double env = smoothstep_envelope(t, config_.ramp_s);
  dp.setZero();
  for (const Sine& s : p.sines)
    dp += s.amplitude * (std::sin(s.omega * t + s.phase) - std::sin(s.phase));
  dp *= env;
  roll = env * p.roll_amplitude * std::sin(p.roll_omega * t);
  yaw = env * 0.5 * p.roll_amplitude * std::sin(0.63 * p.roll_omega * t);
  if (!p.moves.empty()) {
    // Last move that has started.
    auto it = std::upper_bound(p.moves.begin(), p.moves.end(), t,
                               [](double x, const Move& m) { return x < m.t0; });
    if (it != p.moves.begin()) {
      const Move& m = *std::prev(it);
      const double s = min_jerk((t - m.t0) / std::max(m.t1 - m.t0, 1e-9));
      dp += m.p0 + s * (m.p1 - m.p0);
      roll += m.roll0 + s * (m.roll1 - m.roll0);
    }
  }
}

double OperatorModel::lever(int arm, double t) const {
  const Plan& p = plans_[static_cast<std::size_t>(arm)];
  double v = 0.0;
  if (p.grip_omega > 0.0) {
    v += smoothstep_envelope(t, config_.ramp_s) * config_.lever_travel_deg * 0.5 *
         (1.0 - std::cos(p.grip_omega * t));
  }
  if (!p.lever.empty()) {
    auto it = std::upper_bound(p.lever.begin(), p.lever.end(), t,
                               [](double x, const Ramp& r) { return x < r.t0; });
    if (it != p.lever.begin()) {
      const Ramp& r = *std::prev(it);
      v += r.v0 + min_jerk((t - r.t0) / std::max(r.t1 - r.t0, 1e-9)) * (r.v1 - r.v0);
    }
  }
  return v;
}

bool OperatorModel::pedal(int arm, double t) const {
  const Plan& p = plans_[static_cast<std::size_t>(arm)];
  auto it = std::upper_bound(p.pedal.begin(), p.pedal.end(), t,
                             [](double x, const Edge& e) { return x < e.t; });
  return it == p.pedal.begin() ? false : std::prev(it)->pressed;
}

Pose OperatorModel::target(int arm, double t_s) const {
  core::Vec3 dp;
  double roll = 0.0, yaw = 0.0;
  offset(arm, t_s, dp, roll, yaw);
  const Pose& X0 = X_WT0_[static_cast<std::size_t>(arm)];
  Pose X = Pose::Identity();
  X.linear() = X0.linear() * (Eigen::AngleAxisd(roll, core::Vec3::UnitX()) *
                              Eigen::AngleAxisd(yaw, core::Vec3::UnitY()))
                                 .toRotationMatrix();
  X.translation() = X0.translation() + dp;
  return X;
}

void OperatorModel::start(int64_t now_ns) {
  start_ns_ = now_ns;
  started_ = true;
  for (int a = 0; a < kRigArms; ++a) X_WT0_[static_cast<std::size_t>(a)] = world_.X_WT(a);
}

double OperatorModel::script_time_s(int64_t now_ns) const {
  return core::ns_to_s(now_ns - start_ns_);
}

void OperatorModel::update(int64_t now_ns) noexcept {
  if (!started_) start(now_ns);
  const double t = script_time_s(now_ns);
  const double h = 1e-3;  // s, finite-difference step of the target velocity
  const HandImpedanceConfig& k = config_.hand;
  for (int a = 0; a < kRigArms; ++a) {
    const auto i = static_cast<std::size_t>(a);
    OperatorTruth& tr = truth_[i];
    if (!config_.hands[i]) {
      tr.holding = false;
      world_.set_handle_wrench(a, core::Vec3::Zero(), core::Vec3::Zero(),
                               world_.X_WT(a).translation());
      continue;
    }
    const HandsOnInput& in = hands_on_[i];
    Pose X_WH = target(a, t);
    Pose X_WH_prev = target(a, t - h);
    for (Pose* X : {&X_WH, &X_WH_prev}) {
      X->translation() += in.offset_W_m;
      if (in.roll_rad != 0.0) {
        X->linear() = X->linear() * Eigen::AngleAxisd(in.roll_rad, core::Vec3::UnitX());
      }
      if (in.yaw_rad != 0.0) {
        X->linear() = X->linear() * Eigen::AngleAxisd(in.yaw_rad, core::Vec3::UnitY());
      }
    }
    const core::Vec3 v_H = (X_WH.translation() - X_WH_prev.translation()) / h;
    const core::Vec3 w_H = core::log_so3(X_WH.linear() * X_WH_prev.linear().transpose()) / h;
    const Pose X_WT = world_.X_WT(a);
    const core::Vec6 V_WT = world_.V_WT(a);
    tr.X_WH = X_WH;
    tr.v_WH = v_H;
    tr.holding = config_.let_go_at_s < 0.0 || t < config_.let_go_at_s;
    tr.engaged_intent = in.pedal < 0 ? pedal(a, t) : in.pedal > 0;
    tr.lever_deg = !tr.holding ? 0.0 : in.lever_deg < 0.0 ? lever(a, t) : in.lever_deg;
    core::Vec3 f = core::Vec3::Zero(), tau = core::Vec3::Zero();
    if (tr.holding) {
      f = k.k_lin_n_per_m * (X_WH.translation() - X_WT.translation()) +
          k.d_lin_n_s_per_m * (v_H - V_WT.head<3>());
      tau = k.k_rot_nm_per_rad * core::log_so3(X_WH.linear() * X_WT.linear().transpose()) +
            k.d_rot_nm_s_per_rad * (w_H - V_WT.tail<3>());
      f = clamp_norm(f, k.max_force_n);
      tau = clamp_norm(tau, k.max_torque_nm);
    }
    tr.force_W = f;
    tr.torque_W = tau;
    world_.set_handle_wrench(a, f, tau, X_WT.translation());
    world_.set_grasp_lever_deg(a, tr.lever_deg);
    world_.set_pedal(a, tr.engaged_intent);
  }
}

void OperatorModel::attach(LockstepScheduler& scheduler) {
  scheduler.add_node("sim_operator", 0, [this](int64_t now) { update(now); });
}

}  // namespace openmaster::sim
