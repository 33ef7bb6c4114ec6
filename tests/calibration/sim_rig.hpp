#pragma once
// The simulated console as a calibration rig: SimConsole + scheduler, one hand's devices, and a
// simulated operator that performs the requested actions on the world (holds the handle with
// the operator model's hand impedance, hangs the known load as its torque about the wrist axis
// via set_handle_wrench, moves the grasp lever, presses the pedal).

#include <memory>
#include <vector>

#include "calibration/session.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::calibration::test {

class SimRig final : public Operator {
 public:
  explicit SimRig(sim::SimConsoleConfig cfg, int arm = sim::kArmRight) : arm_(arm) {
    console_ = std::make_unique<sim::SimConsole>(cfg, clock_, OPENMASTER_SOURCE_DIR);
    scheduler_ = std::make_unique<sim::LockstepScheduler>(clock_, cfg.scheduler);
    scheduler_->add_node("hand", 0, [this](int64_t now) { hand(now); });
    console_->attach(*scheduler_);
    console_->activate_all();
    world().set_grasp_lever_deg(arm_, 0.0);
  }

  // Default sim config for calibration tests. The shipped truth has q7 stiction 0.065 N·m:
  // breaking away against q7's gravity (up to ≈0.026 N·m here) would need ≈2.3 A commanded,
  // above the 1.5 A limit, so it cannot be characterised inside the safe envelope. This rig uses
  // stiction that still exceeds gravity at every posture but breaks away below 1.5 A.
  static sim::SimConsoleConfig default_config(uint64_t seed = 1) {
    sim::SimConsoleConfig c;
    c.world.truth.seed = seed;
    c.world.truth.wrist_stiction_nm = {0.029, 0.014};
    c.world.truth.wrist_coulomb_nm = {0.020, 0.010};
    return c;
  }

  Rig rig(std::vector<std::string>* log = nullptr) {
    Rig r;
    auto d = console_->devices();
    r.arm = d.arm[static_cast<std::size_t>(arm_)];
    r.wrist = d.wrist[static_cast<std::size_t>(arm_)];
    r.grasp = d.grasp[static_cast<std::size_t>(arm_)];
    r.pedal = d.pedal[static_cast<std::size_t>(arm_)];
    r.tick = [this] { scheduler_->run_for(5'000'000); };
    r.now_ns = [this] { return clock_.now_ns(); };
    r.op = this;
    if (log != nullptr) r.progress = [log](const std::string& s) { log->push_back(s); };
    return r;
  }

  void request(const Request& req) override {
    requests.push_back(req.action);
    switch (req.action) {
      case Action::kHoldWrist: {
        sim::OperatorConfig oc;
        oc.script = sim::OperatorScript::kHold;
        oc.duration_s = 1e6;
        oc.hand.k_rot_nm_per_rad = 20.0;  // a firm grip on the handle
        oc.hand.d_rot_nm_s_per_rad = 0.2;
        hand_ = std::make_unique<sim::OperatorModel>(world(), oc);
        hand_->start(clock_.now_ns());
        break;
      }
      case Action::kReleaseAll:
        hand_.reset();
        load_nm_ = 0.0;
        clear_wrench();
        break;
      case Action::kAttachLoad:
        load_axis_ = req.axis;
        load_nm_ = req.load_torque_nm;
        break;
      case Action::kRemoveLoad:
        load_nm_ = 0.0;
        clear_wrench();
        break;
      case Action::kGraspOpen:
        world().set_grasp_lever_deg(arm_, 0.0);
        break;
      case Action::kGraspClosed:
        world().set_grasp_lever_deg(arm_, closed_lever_deg);
        break;
      case Action::kPressPedal:
        world().set_pedal(arm_, true);
        break;
      case Action::kReleasePedal:
        world().set_pedal(arm_, false);
        break;
    }
    scheduler_->run_for(50'000'000);  // the action takes a moment
  }

  // Axis of wrist joint `axis` in W at the current posture.
  core::Vec3 wrist_axis_W(int axis) {
    const auto& chain = world().true_chain(arm_);
    model::Workspace ws(chain);
    model::VectorX q(sim::kRigArmDof);
    const auto qa = world().q(arm_);
    for (int i = 0; i < sim::kRigArmDof; ++i) q[i] = qa[static_cast<std::size_t>(i)];
    model::forward_kinematics(chain, ws, q);
    const core::Pose X_BJ = ws.X_BJ[static_cast<std::size_t>(6 + axis)];
    return world().X_WB(arm_).rotation() * X_BJ.rotation() * chain.joint(6 + axis).axis;
  }

  sim::LeaderWorld& world() { return console_->world(); }
  sim::SimConsole& console() { return *console_; }
  sim::LockstepScheduler& scheduler() { return *scheduler_; }
  core::SimClock& clock() { return clock_; }
  int arm() const { return arm_; }

  double closed_lever_deg = 19.53;
  std::vector<Action> requests;

 private:
  void clear_wrench() {
    world().set_handle_wrench(arm_, core::Vec3::Zero(), core::Vec3::Zero(),
                              world().X_WT(arm_).translation());
  }
  void hand(int64_t now) {
    if (hand_) {
      hand_->update(now);
      for (int a = 0; a < sim::kRigArms; ++a) {
        if (a != arm_) {
          world().set_handle_wrench(a, core::Vec3::Zero(), core::Vec3::Zero(),
                                    world().X_WT(a).translation());
        }
      }
    } else if (load_nm_ != 0.0) {
      // The known load as its torque about the wrist axis (joint + direction).
      world().set_handle_wrench(arm_, core::Vec3::Zero(), load_nm_ * wrist_axis_W(load_axis_),
                                world().X_WT(arm_).translation());
    }
  }

  int arm_;
  core::SimClock clock_;
  std::unique_ptr<sim::SimConsole> console_;
  std::unique_ptr<sim::LockstepScheduler> scheduler_;
  std::unique_ptr<sim::OperatorModel> hand_;
  int load_axis_ = 1;
  double load_nm_ = 0.0;
};

}  // namespace openmaster::calibration::test
