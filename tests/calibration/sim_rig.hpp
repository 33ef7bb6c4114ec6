#pragma once
// Test adapter: the calibration procedures' Operator on sim::CalibrationRig (the simulated
// console, or the real drivers against the protocol emulators, with the MuJoCo rig as plant).
// Each request is performed by the rig's simulated person and recorded in `requests`.

#include <memory>
#include <string>
#include <vector>

#include "calibration/session.hpp"
#include "sim/calibration_rig.hpp"

namespace openmaster::calibration::test {

class SimRig final : public Operator {
 public:
  explicit SimRig(const sim::SimConsoleConfig& cfg, int arm = sim::kArmRight)
      : rig_(std::make_unique<sim::CalibrationRig>(cfg, arm, OPENMASTER_SOURCE_DIR)) {}
  SimRig(const sim::EmulatedConsoleConfig& cfg, int arm)
      : rig_(std::make_unique<sim::CalibrationRig>(cfg, arm, OPENMASTER_SOURCE_DIR)) {}

  // The default simulated console with the given truth seed (its wrist friction is inside what
  // 1.5 A can break away: docs/calibration.md).
  static sim::SimConsoleConfig default_config(uint64_t seed = 1) {
    sim::SimConsoleConfig c;
    c.world.truth.seed = seed;
    return c;
  }

  Rig rig(std::vector<std::string>* log = nullptr) {
    Rig r;
    const sim::HandDevices h = rig_->hand();
    r.arm = h.arm;
    r.wrist = h.wrist;
    r.grasp = h.grasp;
    r.pedal = h.pedal;
    r.tick = [this] { rig_->tick(); };
    r.now_ns = [this] { return rig_->now_ns(); };
    r.op = this;
    if (log != nullptr) r.progress = [log](const std::string& s) { log->push_back(s); };
    return r;
  }

  void request(const Request& req) override {
    requests.push_back(req.action);
    switch (req.action) {
      case Action::kHoldWrist:
        rig_->hold_wrist();
        break;
      case Action::kReleaseAll:
        rig_->release_all();
        break;
      case Action::kAttachLoad:
        rig_->attach_load(req.axis, req.load_torque_nm);
        break;
      case Action::kRemoveLoad:
        rig_->remove_load();
        break;
      case Action::kGraspOpen:
        rig_->set_grasp_lever_deg(0.0);
        break;
      case Action::kGraspClosed:
        rig_->set_grasp_lever_deg(closed_lever_deg);
        break;
      case Action::kPressPedal:
        rig_->set_pedal(true);
        break;
      case Action::kReleasePedal:
        rig_->set_pedal(false);
        break;
      case Action::kGuideArm:
        targets.push_back(req.target_rad);
        rig_->guide_arm(req.target_rad);
        break;
    }
  }

  sim::CalibrationRig& cal_rig() { return *rig_; }
  sim::LeaderWorld& world() { return rig_->world(); }
  sim::SimConsole& console() { return *rig_->sim_console(); }
  sim::LockstepScheduler& scheduler() { return rig_->scheduler(); }
  core::SimClock& clock() { return rig_->clock(); }
  int arm() const { return rig_->arm(); }

  double closed_lever_deg = 19.53;
  std::vector<Action> requests;
  std::vector<devices::ArmVector> targets;  // of the kGuideArm requests

 private:
  std::unique_ptr<sim::CalibrationRig> rig_;
};

}  // namespace openmaster::calibration::test
