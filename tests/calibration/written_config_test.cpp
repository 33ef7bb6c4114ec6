// The calibrated config, written by the steps and loaded back with load_leader_config, runs the
// leader controllers on the simulated console: the released arm stays put (< 5 mm over 10 s)
// and the motion-gated wrist keeps current flowing ≤ 15 % of the time. Also: safety refusals,
// interrupt handling and atomic writes (the previous file stays untouched).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fcntl.h>
#include <linux/input.h>
#include <unistd.h>

#include "calibration/arm_gravity.hpp"
#include "calibration/grasp_pedal.hpp"
#include "calibration/wrist.hpp"
#include "core/units.hpp"
#include "leader/arm_controller.hpp"
#include "leader/console_model.hpp"
#include "leader/wrist_controller.hpp"
#include "sim_rig.hpp"

namespace openmaster::calibration {
namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("openmaster_cal_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Runs arm-gravity, wrist-current, wrist-kt and a short break-away sweep on one rig and writes
// the resulting config. Shared by the tests below (computed once).
const std::string& calibrated_file() {
  static const std::string path = [] {
    test::SimRig sim(test::SimRig::default_config());
    leader::LeaderConfig cfg = leader::default_leader_config(leader::Side::kRight);
    Session s(sim.rig(), cfg, {}, OPENMASTER_SOURCE_DIR);
    s.hold_arm_here();
    s.run_for(0.5);
    ArmGravityOptions ao;
    ao.postures = 5;
    calibrate_arm_gravity(s, ao).apply(cfg);
    WristCurrentOptions co;
    co.levels_a = {0.3, 1.5};
    co.settle_s = 0.05;
    co.measure_s = 0.1;
    calibrate_wrist_current(s, co).apply(cfg);
    WristBreakawayOptions bo;
    bo.postures = {{0.0, 0.0}, {0.6, 0.0}, {-0.6, 0.0}, {0.0, 0.6}, {0.0, -0.6}};
    bo.breakaway.ramp_a_per_s = 0.5;
    calibrate_wrist_breakaway(s, bo).apply(cfg);
    const std::string p = temp_path("leader_right.yaml");
    write_leader_config(p, cfg);
    return p;
  }();
  return path;
}

// The leader controllers of the right hand on the simulated console, from a loaded config.
struct ControlledRig {
  explicit ControlledRig(const leader::LeaderConfig& cfg)
      : sim(test::SimRig::default_config()),
        model(cfg.model, OPENMASTER_SOURCE_DIR),
        arm(cfg.arm, model),
        wrist{leader::WristAxisController(cfg.wrist, 0),
              leader::WristAxisController(cfg.wrist, 1)} {
    sim.scheduler().add_node("leader_control", 5'000'000, [this](int64_t now) { control(now); });
  }
  void control(int64_t now) {
    auto d = sim.console().devices();
    std::array<devices::WristFeedback, 2> wfb{};
    std::array<double, 2> q_w{};
    for (std::size_t k = 0; k < 2; ++k) {
      (void)d.wrist[0][k]->read(wfb[k]);
      q_w[k] = wrist[k].joint_angle(wfb[k].angle_rad);
    }
    for (std::size_t k = 0; k < 2; ++k)
      (void)d.wrist[0][k]->write_current(wrist[k].update(wfb[k], q_w, now));
    devices::ArmFeedback fb;
    devices::MitCommand cmd;
    (void)d.arm[0]->read(fb);
    arm.update(fb, q_w, now, cmd);
    (void)d.arm[0]->write(cmd);
  }
  test::SimRig sim;
  leader::ConsoleModel model;
  leader::ArmController arm;
  std::array<leader::WristAxisController, 2> wrist;
};

TEST(WrittenConfig, LoadsAndHoldsTheReleasedArm) {
  const leader::LeaderConfig cfg = leader::load_leader_config(calibrated_file());
  EXPECT_EQ(cfg.wrist.breakaway.size(), 5u);
  ControlledRig rig(cfg);
  rig.sim.scheduler().run_for(core::s_to_ns(1.0));  // settle (no hand on the handle)
  const core::Pose X0 = rig.sim.world().X_WT(0);
  rig.sim.scheduler().run_for(core::s_to_ns(10.0));
  const double drift = (rig.sim.world().X_WT(0).translation() - X0.translation()).norm();
  std::printf("released arm, calibrated config: tool-point drift over 10 s %.3f mm\n", 1e3 * drift);
  EXPECT_LT(drift, 0.005);
  EXPECT_TRUE(rig.arm.status().ok);
}

TEST(WrittenConfig, MotionGatedWristDutyStaysLow) {
  const leader::LeaderConfig cfg = leader::load_leader_config(calibrated_file());
  ControlledRig rig(cfg);
  sim::OperatorConfig oc;
  oc.script = sim::OperatorScript::kHold;
  oc.duration_s = 1e6;
  oc.hold_twist_interval_s = 8.0;  // the hand turns the wrist now and then
  sim::OperatorModel op(rig.sim.world(), oc);
  rig.sim.scheduler().add_node("operator", 0, [&](int64_t now) { op.update(now); });
  op.start(rig.sim.clock().now_ns());
  for (int k = 0; k < 2; ++k) rig.sim.world().wrist_motor(0, k).reset();
  rig.sim.scheduler().run_for(core::s_to_ns(24.0));
  double duty = 0;
  for (int k = 0; k < 2; ++k) {
    const auto& m = rig.sim.world().wrist_motor(0, k);
    duty += 0.5 * m.current_on_time_s() / m.elapsed_s();
  }
  std::printf("motion-gated wrist with the calibrated table: duty %.1f %%\n", 100 * duty);
  EXPECT_LE(duty, 0.15);
  EXPECT_GT(duty, 0.0) << "the gate must open while the hand turns the wrist";
}

TEST(Safety, RefusesCurrentAboveTheLimitAndCommandsZero) {
  test::SimRig sim(test::SimRig::default_config());
  Session s(sim.rig(), leader::default_leader_config(leader::Side::kRight), {},
            OPENMASTER_SOURCE_DIR);
  s.set_wrist_current(1, 0.5);
  s.step();
  EXPECT_THROW(s.set_wrist_current(1, 1.6), Aborted);
  s.step();
  EXPECT_EQ(sim.world().wrist_motor(0, 1).commanded_a(), 0.0);
  WristCurrentOptions o;
  o.levels_a = {2.0};
  EXPECT_THROW((void)calibrate_wrist_current(s, o), std::invalid_argument);
  SafetyLimits bad;
  bad.wrist_current_limit_a = 3.0;
  EXPECT_THROW(Session(sim.rig(), leader::default_leader_config(leader::Side::kRight), bad,
                       OPENMASTER_SOURCE_DIR),
               std::invalid_argument);
}

TEST(Safety, UnheldWristAtStallAborts) {
  // Nobody holds the handle: the axis turns, the step aborts and commands zero.
  struct Absent final : Operator {
    void request(const Request&) override {}
  } absent;
  test::SimRig sim(test::SimRig::default_config());
  Rig r = sim.rig();
  r.op = &absent;
  Session s(r, leader::default_leader_config(leader::Side::kRight), {}, OPENMASTER_SOURCE_DIR);
  WristCurrentOptions o;
  o.settle_s = 0.3;
  o.measure_s = 0.5;
  EXPECT_THROW((void)calibrate_wrist_current(s, o), Aborted);
  for (int k = 0; k < 2; ++k) EXPECT_EQ(sim.world().wrist_motor(0, k).commanded_a(), 0.0);
}

TEST(Safety, InterruptLeavesThePreviousConfigUntouched) {
  const std::string path = temp_path("interrupted.yaml");
  const leader::LeaderConfig before = leader::default_leader_config(leader::Side::kRight);
  write_leader_config(path, before);
  const std::string text = slurp(path);
  std::atomic<bool> cancel{false};
  test::SimRig sim(test::SimRig::default_config());
  Rig r = sim.rig();
  r.cancel = &cancel;
  int lines = 0;
  r.progress = [&](const std::string&) {
    if (++lines == 3) cancel = true;  // "Ctrl-C" in the middle of the sweep
  };
  Session s(r, before, {}, OPENMASTER_SOURCE_DIR);
  leader::LeaderConfig out = before;
  try {
    WristBreakawayOptions o;
    o.postures = {{0.0, 0.0}, {0.5, 0.0}, {-0.5, 0.0}};
    o.breakaway.ramp_a_per_s = 1.0;
    calibrate_wrist_breakaway(s, o).apply(out);
    write_leader_config(path, out);
    FAIL() << "the step should have been interrupted";
  } catch (const Aborted& e) {
    EXPECT_NE(std::string(e.what()).find("interrupted"), std::string::npos);
  }
  EXPECT_EQ(slurp(path), text);
  for (int k = 0; k < 2; ++k) EXPECT_EQ(sim.world().wrist_motor(0, k).commanded_a(), 0.0);
  // No temporary file is left beside it.
  int others = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(std::filesystem::path(path).parent_path())) {
    if (e.path().string().rfind(path + ".tmp", 0) == 0) ++others;
  }
  EXPECT_EQ(others, 0);
  std::filesystem::remove(path);
}

TEST(Safety, InvalidResultIsNotWritten) {
  const std::string path = temp_path("invalid.yaml");
  write_leader_config(path, leader::default_leader_config(leader::Side::kRight));
  const std::string text = slurp(path);
  leader::LeaderConfig bad = leader::default_leader_config(leader::Side::kRight);
  bad.wrist.current_ratio = -1.0;
  EXPECT_ANY_THROW(write_leader_config(path, bad));
  EXPECT_EQ(slurp(path), text);
  std::filesystem::remove(path);
}

TEST(Pedal, ReadsTheKeyCodeFromRawInputRecords) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::fcntl(fds[0], F_SETFL, O_NONBLOCK);
  auto put = [&](uint16_t type, uint16_t code, int32_t value) {
    struct input_event ev {};
    ev.type = type;
    ev.code = code;
    ev.value = value;
    ASSERT_EQ(::write(fds[1], &ev, sizeof ev), static_cast<ssize_t>(sizeof ev));
  };
  std::string carry;
  put(EV_MSC, 4, 458757);
  EXPECT_FALSE(read_key_press(fds[0], carry).has_value());
  put(EV_KEY, 30, 1);  // KEY_A press
  put(EV_SYN, 0, 0);
  const auto code = read_key_press(fds[0], carry);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 30);
  ::close(fds[0]);
  ::close(fds[1]);
}

}  // namespace
}  // namespace openmaster::calibration
