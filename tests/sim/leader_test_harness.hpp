#pragma once
// Test harness: the simulated console with the leader's controllers in the loop (tests may use
// the leader part; the sim part itself does not). Controllers run as 200 Hz scheduler nodes on
// the device interfaces only, exactly as on hardware.

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "core/clock.hpp"
#include "core/units.hpp"
#include "leader/arm_controller.hpp"
#include "leader/config.hpp"
#include "leader/console_model.hpp"
#include "leader/wrist_controller.hpp"
#include "sim/leader_oracle.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::sim::test {

// Console + operator + leader controllers, all on one SimClock.
class ControlledRig {
 public:
  struct Options {
    OperatorConfig op;
    bool calibrated = true;  // false: S_g = 1, τ_b = 0 (raw URDF gravity)
    leader::WristMode wrist_mode = leader::WristMode::kMotionGated;
    // Per-arm override of wrist_mode (e.g. current-on on one hand, motion-gated on the other).
    std::array<std::optional<leader::WristMode>, kRigArms> arm_wrist_mode{};
    bool wrist_control = true;
    uint64_t truth_seed = 1;
  };

  explicit ControlledRig(const Options& options) : options_(options) {
    SimConsoleConfig cfg;
    cfg.world.truth.seed = options.truth_seed;
    console_ = std::make_unique<SimConsole>(cfg, clock_, OPENMASTER_SOURCE_DIR);
    scheduler_ = std::make_unique<LockstepScheduler>(clock_, cfg.scheduler);
    op_ = std::make_unique<OperatorModel>(console_->world(), options.op);
    // Operator first (it sets the rig inputs of this tick), then the device nodes.
    op_->attach(*scheduler_);
    console_->attach(*scheduler_);
    console_->activate_all();
    for (int a = 0; a < kRigArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      models_[i] = std::make_unique<leader::ConsoleModel>(console_->world().nominal_chain());
      leader::ArmControlConfig ac;
      if (options.calibrated) {
        const ArmCalibration cal =
            oracle_arm_calibration(console_->world(), a, cfg.world.arms[i].q0_rad);
        ac.gravity_scale = cal.gravity_scale;
        ac.bias_torque_nm = cal.bias_torque_nm;
      } else {
        ac.gravity_scale.fill(1.0);
        ac.bias_torque_nm.fill(0.0);
      }
      S_g_[i] = ac.gravity_scale;
      tau_b_[i] = ac.bias_torque_nm;
      arm_[i] = std::make_unique<leader::ArmController>(ac, *models_[i]);
      leader::WristConfig wc;
      wc.mode = options.arm_wrist_mode[i].value_or(options.wrist_mode);
      if (wc.mode == leader::WristMode::kCurrentOn) {
        // The paper's earlier current-on implementation: full holding current, no derating,
        // only the 48 °C cut-off.
        wc.thermal.derate_start_c = wc.thermal.cutoff_c;
      }
      // Controller thermal estimate identified on this rig (its defaults describe another unit).
      const WristMotorConfig& mc = cfg.world.wrist_motor;
      wc.thermal.winding_resistance_ohm = mc.winding_resistance_ohm;
      wc.thermal.thermal_resistance_k_per_w = mc.thermal_resistance_k_per_w;
      wc.thermal.thermal_capacitance_j_per_k = mc.thermal_capacity_j_per_k;
      wc.thermal.ambient_c = mc.ambient_c;
      wc.thermal.initial_c = mc.initial_c;
      for (int k = 0; k < kWristAxes; ++k) {
        wrist_[i][static_cast<std::size_t>(k)] =
            std::make_unique<leader::WristAxisController>(wc, k);
      }
    }
    scheduler_->add_node("leader_control", 5'000'000, [this](int64_t now) { control(now); });
  }

  void control(int64_t now) {
    ConsoleDevices dev = console_->devices();
    for (int a = 0; a < kRigArms; ++a) {
      const auto i = static_cast<std::size_t>(a);
      std::array<devices::WristFeedback, 2> wfb{};
      std::array<double, 2> q_w{};
      for (std::size_t k = 0; k < 2; ++k) {
        (void)dev.wrist[i][k]->read(wfb[k]);
        q_w[k] = wrist_[i][k]->joint_angle(wfb[k].angle_rad);
      }
      if (options_.wrist_control) {
        for (std::size_t k = 0; k < 2; ++k) {
          (void)dev.wrist[i][k]->write_current(wrist_[i][k]->update(wfb[k], q_w, now));
        }
      }
      devices::ArmFeedback fb;
      devices::MitCommand cmd;
      (void)dev.arm[i]->read(fb);
      arm_[i]->update(fb, q_w, now, cmd);
      (void)dev.arm[i]->write(cmd);
    }
  }

  core::SimClock& clock() { return clock_; }
  SimConsole& console() { return *console_; }
  LeaderWorld& world() { return console_->world(); }
  LockstepScheduler& scheduler() { return *scheduler_; }
  OperatorModel& op() { return *op_; }
  leader::ArmController& arm(int a) { return *arm_[static_cast<std::size_t>(a)]; }
  leader::WristAxisController& wrist(int a, int k) {
    return *wrist_[static_cast<std::size_t>(a)][static_cast<std::size_t>(k)];
  }
  const devices::ArmVector& S_g(int a) const { return S_g_[static_cast<std::size_t>(a)]; }
  const devices::ArmVector& tau_b(int a) const { return tau_b_[static_cast<std::size_t>(a)]; }

 private:
  Options options_;
  core::SimClock clock_;
  std::unique_ptr<SimConsole> console_;
  std::unique_ptr<LockstepScheduler> scheduler_;
  std::unique_ptr<OperatorModel> op_;
  std::array<std::unique_ptr<leader::ConsoleModel>, kRigArms> models_;
  std::array<std::unique_ptr<leader::ArmController>, kRigArms> arm_;
  std::array<std::array<std::unique_ptr<leader::WristAxisController>, 2>, kRigArms> wrist_;
  std::array<devices::ArmVector, kRigArms> S_g_{}, tau_b_{};
};

}  // namespace openmaster::sim::test
