#include "sim/calibration_rig.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "model/chain.hpp"

namespace openmaster::sim {

namespace {
void check_arm(int arm) {
  if (arm != kArmRight && arm != kArmLeft) {
    throw std::invalid_argument("calibration rig: arm must be 0 (right) or 1 (left), got " +
                                std::to_string(arm));
  }
}
}  // namespace

CalibrationRig::CalibrationRig(const SimConsoleConfig& config, int arm,
                               const std::string& source_dir)
    : arm_(arm) {
  check_arm(arm);
  sim_ = std::make_unique<SimConsole>(config, clock_, source_dir);
  world_ = &sim_->world();
  scheduler_ = std::make_unique<LockstepScheduler>(clock_, config.scheduler);
  scheduler_->add_node("hand", 0, [this](int64_t now) { hand_tick(now); });
  sim_->attach(*scheduler_);
  sim_->activate_all();
  start(sim_->devices());
}

CalibrationRig::CalibrationRig(const EmulatedConsoleConfig& config, int arm,
                               const std::string& source_dir)
    : arm_(arm) {
  check_arm(arm);
  emulated_ = std::make_unique<EmulatedConsole>(config, clock_, source_dir);
  world_ = &emulated_->world();
  scheduler_ = std::make_unique<LockstepScheduler>(clock_, config.console.scheduler);
  scheduler_->add_node("hand", 0, [this](int64_t now) { hand_tick(now); });
  emulated_->attach(*scheduler_);
  // Only this hand's drivers are brought up (the other hand's emulators stay silent).
  const ConsoleDevices all = emulated_->devices();
  const auto i = static_cast<std::size_t>(arm);
  devices::Device* mine[] = {all.arm[i], all.wrist[i][0], all.wrist[i][1], all.grasp[i],
                             all.pedal[i]};
  for (devices::Device* d : mine) {
    d->configure();
    d->activate();
  }
  start(all);
  // Wait (simulated time, at most 0.1 s) for the first feedback of this hand's drivers, so that
  // a step starts from the measured posture rather than from an empty reading.
  for (int k = 0; k < 20; ++k) {
    devices::ArmFeedback afb;
    devices::WristFeedback w0, w1;
    if (hand_.arm->read(afb) && afb.stamp_ns >= 0 && hand_.wrist[0]->read(w0) && w0.stamp_ns >= 0 &&
        hand_.wrist[1]->read(w1) && w1.stamp_ns >= 0) {
      break;
    }
    // The MF4005 answers commands only: zero current asks for a reply.
    (void)hand_.wrist[0]->write_current(0.0);
    (void)hand_.wrist[1]->write_current(0.0);
    tick();
  }
}

CalibrationRig::~CalibrationRig() {
  // Drivers down before the emulators and the world go (the grasp reader thread joins here).
  if (emulated_) {
    const ConsoleDevices all = emulated_->devices();
    const auto i = static_cast<std::size_t>(arm_);
    devices::Device* mine[] = {all.arm[i], all.wrist[i][0], all.wrist[i][1], all.grasp[i],
                               all.pedal[i]};
    for (devices::Device* d : mine) d->deactivate();
  }
}

void CalibrationRig::start(const ConsoleDevices& all) {
  const auto i = static_cast<std::size_t>(arm_);
  hand_.arm = all.arm[i];
  hand_.wrist = all.wrist[i];
  hand_.grasp = all.grasp[i];
  hand_.pedal = all.pedal[i];
  world_->set_grasp_lever_deg(arm_, 0.0);
}

void CalibrationRig::settle() {
  if (!emulated_) {
    scheduler_->run_for(core::s_to_ns(settle_s));
    return;
  }
  // The drivers keep their watchdogs: while the person acts, the host loop goes on commanding
  // zero wrist current (the procedures' rule while a person is asked to do something).
  const auto n = static_cast<int>(std::llround(settle_s * 1e9 / static_cast<double>(kTickNs)));
  for (int k = 0; k < n; ++k) {
    (void)hand_.wrist[0]->write_current(0.0);
    (void)hand_.wrist[1]->write_current(0.0);
    tick();
  }
}

void CalibrationRig::hold_wrist() {
  OperatorConfig oc;
  oc.script = OperatorScript::kHold;
  oc.duration_s = 1e6;
  oc.hand.k_rot_nm_per_rad = 20.0;  // a firm grip on the handle
  oc.hand.d_rot_nm_s_per_rad = 0.2;
  grip_ = std::make_unique<OperatorModel>(*world_, oc);
  grip_->start(clock_.now_ns());
  settle();
}

void CalibrationRig::guide_arm(const PiperVector& q_rad) {
  const RigVector q = world_->q(arm_);
  PiperVector from{};
  for (std::size_t j = 0; j < 6; ++j) from[j] = q[j];
  guide_ = std::make_unique<ArmGuide>(from, q_rad, clock_.now_ns());
  scheduler_->run_for(core::s_to_ns(guide_->duration_s()));
  settle();
}

void CalibrationRig::release_all() {
  grip_.reset();
  guide_.reset();
  world_->set_arm_hand_torque(arm_, PiperVector{});
  load_nm_ = 0.0;
  clear_wrench();
  settle();
}

void CalibrationRig::attach_load(int axis, double torque_nm) {
  if (axis != 0 && axis != 1) {
    throw std::invalid_argument("calibration rig: load axis must be 0 (q7) or 1 (q8), got " +
                                std::to_string(axis));
  }
  load_axis_ = axis;
  load_nm_ = torque_nm;
  settle();
}

void CalibrationRig::remove_load() {
  load_nm_ = 0.0;
  clear_wrench();
  settle();
}

void CalibrationRig::set_grasp_lever_deg(double lever_deg) {
  world_->set_grasp_lever_deg(arm_, lever_deg);
  settle();
}

void CalibrationRig::set_pedal(bool pressed) {
  world_->set_pedal(arm_, pressed);
  settle();
}

ArmGuide::ArmGuide(const PiperVector& from_rad, const PiperVector& to_rad, int64_t t0_ns)
    : from_(from_rad), to_(to_rad), t0_ns_(t0_ns) {
  double dmax = 0.0;
  for (std::size_t j = 0; j < 6; ++j) dmax = std::max(dmax, std::abs(to_[j] - from_[j]));
  duration_s_ = std::max(1.0, 1.875 * dmax / kPaceRadS);  // minimum jerk: peak 1.875·Δ/T
}

PiperVector ArmGuide::torque_nm(const PiperVector& q_rad, const PiperVector& qd_rad_s,
                                int64_t now_ns, double dt_s) noexcept {
  const double x = std::clamp(1e-9 * static_cast<double>(now_ns - t0_ns_) / duration_s_, 0.0, 1.0);
  const double a = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
  const double da = 30.0 * x * x * (1.0 - x) * (1.0 - x) / duration_s_;  // d a / d t, 1/s
  PiperVector tau{};
  for (std::size_t j = 0; j < 6; ++j) {
    const double d = to_[j] - from_[j];
    const double e = from_[j] + a * d - q_rad[j];
    const double bound = 0.1 * kCorrectionS;  // the correction exerts at most K·0.1 rad
    integral_rad_s_[j] = std::clamp(integral_rad_s_[j] + e * dt_s, -bound, bound);
    tau[j] = kStiffnessNmPerRad[j] * (e + integral_rad_s_[j] / kCorrectionS) +
             kDampingNmSPerRad[j] * (da * d - qd_rad_s[j]);
  }
  return tau;
}

void ArmGuide::act(LeaderWorld& world, int arm, int64_t now_ns) noexcept {
  const RigVector q = world.q(arm), qd = world.qd(arm);
  PiperVector qa{}, qda{};
  for (std::size_t j = 0; j < 6; ++j) {
    qa[j] = q[j];
    qda[j] = qd[j];
  }
  world.set_arm_hand_torque(arm, torque_nm(qa, qda, now_ns, world.dt_s()));
}

core::Vec3 wrist_axis_W(const LeaderWorld& world, int arm, int axis) {
  const auto& chain = world.true_chain(arm);
  model::Workspace ws(chain);
  model::VectorX q(kRigArmDof);
  const auto qa = world.q(arm);
  for (int i = 0; i < kRigArmDof; ++i) q[i] = qa[static_cast<std::size_t>(i)];
  model::forward_kinematics(chain, ws, q);
  const core::Pose X_BJ = ws.X_BJ[static_cast<std::size_t>(6 + axis)];
  return world.X_WB(arm).rotation() * X_BJ.rotation() * chain.joint(6 + axis).axis;
}

core::Vec3 CalibrationRig::wrist_axis_W(int axis) const {
  return sim::wrist_axis_W(*world_, arm_, axis);
}

void CalibrationRig::clear_wrench() {
  world_->set_handle_wrench(arm_, core::Vec3::Zero(), core::Vec3::Zero(),
                            world_->X_WT(arm_).translation());
}

void CalibrationRig::hand_tick(int64_t now) {
  if (guide_) guide_->act(*world_, arm_, now);
  if (grip_) {
    grip_->update(now);
    // The operator model holds every hand it is configured for; only this one is gripped.
    for (int a = 0; a < kRigArms; ++a) {
      if (a != arm_) {
        world_->set_handle_wrench(a, core::Vec3::Zero(), core::Vec3::Zero(),
                                  world_->X_WT(a).translation());
      }
    }
  } else if (load_nm_ != 0.0) {
    world_->set_handle_wrench(arm_, core::Vec3::Zero(), load_nm_ * wrist_axis_W(load_axis_),
                              world_->X_WT(arm_).translation());
  }
}

}  // namespace openmaster::sim
