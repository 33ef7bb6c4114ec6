// Device faults injected through sim::Faulty* decorators around the simulated console's devices,
// with leader::ConsoleHand (the whole 200 Hz cycle of the right hand) in the loop on a procedure
// operator script. For each fault: a defined safe state (arm damped hold, wrist current 0, the
// matching master-sample flag cleared), a visible reason (the controller's fault enum), and
// recovery without restarting once the fault is removed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>

#include "core/clock.hpp"
#include "core/units.hpp"
#include "leader/config.hpp"
#include "leader/console_hand.hpp"
#include "sim/fault_devices.hpp"
#include "sim/leader_oracle.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::sim {
namespace {

constexpr int64_t kCyclePeriodNs = 5'000'000;
namespace flags = leader::sample_flags;

struct Window {
  int cycles = 0;
  int flag_cleared = 0;            // cycles with the expected flag cleared (after the settle time)
  int safe = 0;                    // cycles where the check said "safe state"
  double max_wrist_current_a = 0;  // |command| reaching the drive, A
  bool engaged_seen = false;
};

class FaultRig {
 public:
  // hold_right: the operator model holds the right handle (and works its pedal); false leaves
  // the pedal to the test (LeaderWorld::set_pedal).
  explicit FaultRig(bool hold_right = true)
      : console_(SimConsoleConfig{}, clock_, OPENMASTER_SOURCE_DIR),
        scheduler_(clock_, console_.config().scheduler) {
    OperatorConfig op;
    op.seed = 5;
    op.script = OperatorScript::kProcedure;
    op.duration_s = 30.0;
    op.clutch_rate_per_min = 0.0;
    op.grip_rate_per_min = 0.0;  // lever at rest (open): inside the default grasp calibration
    op.hands = {hold_right, false};
    op_ = std::make_unique<OperatorModel>(console_.world(), op);
    op_->attach(scheduler_);
    console_.attach(scheduler_);
    ConsoleDevices dev = console_.devices();
    arm_ = std::make_unique<FaultyLeaderArm>(*dev.arm[0]);
    wrist_[0] = std::make_unique<FaultyWristMotor>(*dev.wrist[0][0]);
    wrist_[1] = std::make_unique<FaultyWristMotor>(*dev.wrist[0][1]);
    grasp_ = std::make_unique<FaultyGraspSensor>(*dev.grasp[0]);
    pedal_ = std::make_unique<FaultyClutchPedal>(*dev.pedal[0]);
    leader::LeaderConfig lc = leader::default_leader_config(leader::Side::kRight);
    const auto& placement = console_.world().config().arms[0];
    lc.placement.base_xyz_m = placement.base_xyz_m;
    lc.placement.base_rpy_rad = placement.base_rpy_rad;
    lc.model = console_.world().config().chain;
    const ArmCalibration cal = oracle_arm_calibration(console_.world(), 0, placement.q0_rad);
    lc.arm.gravity_scale = cal.gravity_scale;
    lc.arm.bias_torque_nm = cal.bias_torque_nm;
    // Grasp calibration of the simulated sensor: open at its zero angle (unwrapped below 360°).
    const SimGraspConfig& gc = console_.config().grasp;
    lc.grasp.sign = gc.sign;
    lc.grasp.open_deg = gc.zero_deg[0] > 180.0 ? gc.zero_deg[0] - 360.0 : gc.zero_deg[0];
    lc.grasp.closed_deg = lc.grasp.open_deg + 19.53 * gc.gear_ratio;
    hand_ = std::make_unique<leader::ConsoleHand>(
        lc, OPENMASTER_SOURCE_DIR,
        leader::ConsoleHandDevices{
            arm_.get(), {wrist_[0].get(), wrist_[1].get()}, grasp_.get(), pedal_.get()});
    hand_->activate();
    op_->start(clock_.now_ns());
    scheduler_.add_node("console", kCyclePeriodNs, [&](int64_t now) {
      (void)hand_->cycle(now);
      if (on_cycle_) on_cycle_(now);
    });
  }

  // Runs `seconds`; `check` is called after each cycle once `settle_s` has passed.
  Window run(double seconds, double settle_s, const std::function<bool()>& safe_check,
             uint8_t expect_cleared) {
    Window w;
    const int64_t start = clock_.now_ns();
    on_cycle_ = [&, start](int64_t now) {
      if (now - start < core::s_to_ns(settle_s)) return;
      ++w.cycles;
      const leader::MasterSample& s = hand_->sample();
      if (expect_cleared != 0 && (s.flags & expect_cleared) == 0) ++w.flag_cleared;
      if (safe_check()) {
        ++w.safe;
      } else if (w.cycles - w.safe == 1) {
        std::printf("  first unsafe cycle %d: flags 0x%x arm %s/%s wrist %s grasp %s\n", w.cycles,
                    s.flags, leader::arm_state_name(hand_->arm_status().state),
                    leader::arm_fault_name(hand_->arm_status().fault),
                    leader::wrist_fault_name(hand_->wrist_status(0).fault),
                    leader::grasp_fault_name(hand_->grasp_status().fault));
      }
      w.max_wrist_current_a =
          std::max({w.max_wrist_current_a, std::abs(wrist_[0]->last_current_a()),
                    std::abs(wrist_[1]->last_current_a())});
      if (s.clutch == 1) w.engaged_seen = true;
    };
    scheduler_.run_for(core::s_to_ns(seconds));
    on_cycle_ = nullptr;
    return w;
  }

  // Healthy: every flag set on every cycle after the settle time.
  Window healthy(double seconds, double settle_s) {
    return run(
        seconds, settle_s,
        [&] {
          return (hand_->sample().flags & flags::kValid) != 0 &&
                 (hand_->sample().flags & (flags::kArmOk | flags::kWristOk | flags::kGraspOk)) ==
                     (flags::kArmOk | flags::kWristOk | flags::kGraspOk);
        },
        0);
  }

  leader::ConsoleHand& hand() { return *hand_; }
  FaultyLeaderArm& arm() { return *arm_; }
  FaultyWristMotor& wrist(int i) { return *wrist_[static_cast<std::size_t>(i)]; }
  FaultyGraspSensor& grasp() { return *grasp_; }
  FaultyClutchPedal& pedal() { return *pedal_; }
  LeaderWorld& world() { return console_.world(); }

 private:
  core::SimClock clock_;
  SimConsole console_;
  LockstepScheduler scheduler_;
  std::unique_ptr<OperatorModel> op_;
  std::unique_ptr<FaultyLeaderArm> arm_;
  std::array<std::unique_ptr<FaultyWristMotor>, 2> wrist_;
  std::unique_ptr<FaultyGraspSensor> grasp_;
  std::unique_ptr<FaultyClutchPedal> pedal_;
  std::unique_ptr<leader::ConsoleHand> hand_;
  std::function<void(int64_t)> on_cycle_;
};

void expect_all_cycles(const Window& w, const char* what) {
  EXPECT_GT(w.cycles, 0) << what;
  EXPECT_EQ(w.safe, w.cycles) << what;
}

TEST(DeviceFault, ArmFeedbackSilenceAndStatusBitsGiveDampedHoldAndRecover) {
  FaultRig rig;
  expect_all_cycles(rig.healthy(1.5, 1.0), "healthy before");
  auto arm_held = [&] {
    const auto& st = rig.hand().arm_status();
    return (st.state == leader::ArmState::kGravityHold ||
            st.state == leader::ArmState::kDampedHold) &&
           !st.ok && st.fault != leader::ArmFault::kNone;
  };
  // PiPER feedback silence (or a bus-off: nothing arrives).
  rig.arm().set_silent(true);
  Window w = rig.run(0.5, 0.05, arm_held, flags::kArmOk);
  expect_all_cycles(w, "silence → damped hold");
  EXPECT_EQ(w.flag_cleared, w.cycles);
  EXPECT_EQ(rig.hand().arm_status().fault, leader::ArmFault::kStale);
  rig.arm().set_silent(false);
  expect_all_cycles(rig.healthy(1.0, 0.5), "recovered after silence");
  // Bus-off reported by the driver, and a joint error bit.
  for (uint32_t bits : {devices::arm_status::kCommError, devices::arm_status::kJointError,
                        devices::arm_status::kOverTemperature}) {
    rig.arm().set_status_bits(bits);
    w = rig.run(0.3, 0.02, arm_held, flags::kArmOk);
    expect_all_cycles(w, "status bit → damped hold");
    EXPECT_EQ(w.flag_cleared, w.cycles);
    EXPECT_EQ(rig.hand().arm_status().fault, leader::ArmFault::kStatusBits);
    rig.arm().set_status_bits(0);
    expect_all_cycles(rig.healthy(1.0, 0.5), "recovered after status bit");
  }
}

TEST(DeviceFault, WristErrorSilenceAndOverTemperatureCutTheCurrent) {
  FaultRig rig;
  expect_all_cycles(rig.healthy(1.5, 1.0), "healthy before");
  auto wrist_off = [&] {
    return rig.wrist(0).last_current_a() == 0.0 && !rig.hand().wrist_status(0).ok;
  };
  // MF4005 error state.
  rig.wrist(0).set_error_bits(0x08);
  Window w = rig.run(0.4, 0.02, wrist_off, flags::kWristOk);
  expect_all_cycles(w, "drive error → current 0");
  EXPECT_EQ(w.flag_cleared, w.cycles);
  EXPECT_EQ(rig.hand().wrist_status(0).fault, leader::WristFault::kDriveError);
  rig.wrist(0).set_error_bits(0);
  expect_all_cycles(rig.healthy(1.0, 0.5), "recovered after drive error");
  // Feedback silence.
  rig.wrist(1).set_silent(true);
  w = rig.run(
      0.4, 0.05,
      [&] { return rig.wrist(1).last_current_a() == 0.0 && !rig.hand().wrist_status(1).ok; },
      flags::kWristOk);
  expect_all_cycles(w, "silence → current 0");
  EXPECT_EQ(rig.hand().wrist_status(1).fault, leader::WristFault::kStale);
  rig.wrist(1).set_silent(false);
  expect_all_cycles(rig.healthy(1.0, 0.5), "recovered after silence");
  // Over-temperature reported by the drive: thermal cut-off, current 0, reason visible.
  rig.wrist(0).set_reported_temperature_c(80.0);
  w = rig.run(
      0.4, 0.02,
      [&] {
        return rig.wrist(0).last_current_a() == 0.0 &&
               rig.hand().wrist_status(0).thermal.state == leader::ThermalState::kCutOff;
      },
      0);
  expect_all_cycles(w, "over-temperature → cut-off");
  rig.wrist(0).set_reported_temperature_c(25.0);
  w = rig.run(
      1.0, 0.5,
      [&] { return rig.hand().wrist_status(0).thermal.state != leader::ThermalState::kCutOff; }, 0);
  expect_all_cycles(w, "cooled → current allowed again");
}

TEST(DeviceFault, GraspUnplugAndGarbageClearTheGraspFlagAndRecover) {
  FaultRig rig;
  expect_all_cycles(rig.healthy(1.5, 1.0), "healthy before");
  auto grasp_bad = [&] {
    return !rig.hand().grasp_status().ok &&
           rig.hand().grasp_status().fault != leader::GraspFault::kNone;
  };
  rig.grasp().set_unplugged(true);
  Window w = rig.run(0.4, 0.05, grasp_bad, flags::kGraspOk);
  expect_all_cycles(w, "unplugged");
  EXPECT_EQ(w.flag_cleared, w.cycles);
  EXPECT_EQ(rig.hand().grasp_status().fault, leader::GraspFault::kStale);
  rig.grasp().set_unplugged(false);
  expect_all_cycles(rig.healthy(1.0, 0.5), "replugged");
  rig.grasp().set_garbage(std::nan(""));
  w = rig.run(0.4, 0.05, grasp_bad, flags::kGraspOk);
  expect_all_cycles(w, "NaN garbage");
  EXPECT_EQ(rig.hand().grasp_status().fault, leader::GraspFault::kNonFinite);
  rig.grasp().clear_garbage();
  expect_all_cycles(rig.healthy(1.0, 0.5), "clean again");
}

TEST(DeviceFault, PedalLossReleasesAndAStuckReleasedPedalNeverEngages) {
  FaultRig rig(false);
  rig.healthy(1.5, 1.0);
  // Hold the pedal down from the operator side so the hand is engaged.
  rig.world().set_pedal(0, true);
  Window w = rig.healthy(0.5, 0.3);
  ASSERT_TRUE(w.engaged_seen);
  // Pedal lost (unplugged): released, reason visible, clutch 0 in the master state.
  rig.pedal().set_lost(true);
  w = rig.run(
      1.0, 0.55,  // stale after ClutchConfig::stale_after_s = 0.5 s
      [&] {
        const auto& c = rig.hand().clutch_status();
        return !c.ok && !c.engaged && c.fault != leader::ClutchFault::kNone &&
               rig.hand().sample().clutch == 0;
      },
      0);
  expect_all_cycles(w, "pedal lost → released");
  rig.pedal().set_lost(false);
  // Back, still held down: must be released once before it engages again.
  w = rig.run(
      0.3, 0.1, [&] { return rig.hand().sample().clutch == 0; }, 0);
  expect_all_cycles(w, "no engagement until released");
  rig.world().set_pedal(0, false);
  rig.run(
      0.2, 0.0, [] { return true; }, 0);
  rig.world().set_pedal(0, true);
  w = rig.run(
      0.4, 0.2, [&] { return rig.hand().sample().clutch == 1; }, 0);
  expect_all_cycles(w, "re-engaged after release");
  // Stuck released: pressing does nothing.
  rig.world().set_pedal(0, false);
  rig.run(
      0.2, 0.0, [] { return true; }, 0);
  rig.pedal().set_stuck(false);
  rig.world().set_pedal(0, true);
  w = rig.run(
      0.5, 0.1, [&] { return rig.hand().sample().clutch == 0; }, 0);
  expect_all_cycles(w, "stuck released never engages");
  rig.pedal().unstick();
}

}  // namespace
}  // namespace openmaster::sim
