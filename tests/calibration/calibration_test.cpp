// Every calibration step end to end on the simulated console with seeded true parameters — on
// the simulated devices, and on the real drivers against the protocol emulators (same MuJoCo
// rig as plant): the fitted values are compared with the truth the world was built from.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>

#include "calibration/arm_gravity.hpp"
#include "calibration/grasp_pedal.hpp"
#include "calibration/wrist.hpp"
#include "core/config.hpp"
#include "leader/grasp.hpp"
#include "model/chain.hpp"
#include "sim_rig.hpp"

namespace openmaster::calibration {
namespace {

leader::LeaderConfig base_config() {
  leader::LeaderConfig c = leader::default_leader_config(leader::Side::kRight);
  return c;
}

// Commanded current (motor sign) that holds gravity on wrist axis k at the world's current
// posture, and the commanded current of the stiction, per the world's truth.
struct WristTruth {
  std::array<double, 2> i_g{}, i_f{};
};
WristTruth wrist_truth(sim::LeaderWorld& w, int arm, const std::array<double, 2>& q_w) {
  const auto& chain = w.true_chain(arm);
  model::Workspace ws(chain);
  model::VectorX q(sim::kRigArmDof), g(sim::kRigArmDof);
  const auto qa = w.q(arm);
  for (int i = 0; i < 6; ++i) q[i] = qa[static_cast<std::size_t>(i)];
  q[6] = q_w[0];
  q[7] = q_w[1];
  model::gravity(chain, ws, q, g);
  const auto& t = w.config().truth;
  const auto& m = w.config().wrist_motor;
  WristTruth r;
  for (std::size_t k = 0; k < 2; ++k) {
    const double per_a = m.kt_nm_per_a * m.delivered_ratio;  // N·m per commanded A
    r.i_g[k] = t.wrist_motor_sign[k] * g[static_cast<int>(6 + k)] / per_a;
    r.i_f[k] = t.wrist_stiction_nm[k] / per_a;
  }
  return r;
}

TEST(CalibrateWristCurrent, RecoversTheReportedToCommandedRatio) {
  test::SimRig sim(test::SimRig::default_config());
  std::vector<std::string> log;
  Session s(sim.rig(&log), base_config(), {}, OPENMASTER_SOURCE_DIR);
  WristCurrentOptions o;
  o.settle_s = 0.1;
  o.measure_s = 0.2;
  const auto r = calibrate_wrist_current(s, o);
  const double truth = sim.world().config().wrist_motor.delivered_ratio;
  std::printf("%s", r.summary().c_str());
  EXPECT_EQ(r.levels.size(), 16u);
  EXPECT_NEAR(r.ratio, truth, 0.02 * truth);
  EXPECT_LT(r.ratio_spread, 0.03);
  EXPECT_FALSE(log.empty());
  ASSERT_GE(sim.requests.size(), 2u);
  EXPECT_EQ(sim.requests.front(), Action::kHoldWrist);
}

TEST(CalibrateWristCurrent, DifferentSeededRatioIsFound) {
  auto cfg = test::SimRig::default_config(3);
  cfg.world.wrist_motor.delivered_ratio = 0.80;
  test::SimRig sim(cfg);
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  WristCurrentOptions o;
  o.levels_a = {0.4, 1.2};
  o.settle_s = 0.05;
  o.measure_s = 0.1;
  EXPECT_NEAR(calibrate_wrist_current(s, o).ratio, 0.80, 0.016);
}

TEST(CalibrateWristKt, RecoversTheTorqueConstant) {
  test::SimRig sim(test::SimRig::default_config());
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  WristKtOptions o;
  o.repeats = 1;
  o.breakaway.ramp_a_per_s = 0.4;
  o.current_ratio = sim.world().config().wrist_motor.delivered_ratio;
  const auto r = calibrate_wrist_kt(s, o);
  std::printf("%s", r.summary().c_str());
  const double truth = sim.world().config().wrist_motor.kt_nm_per_a;
  EXPECT_NEAR(r.kt_nm_per_a, truth, 0.05 * truth);
  EXPECT_GT(r.kt_sigma_nm_per_a, 0.0);
  EXPECT_LT(r.kt_sigma_nm_per_a, 0.1 * truth);
}

// The shipped table writes ±π/2 as ±1.5708 rad (3.7 µrad past it): the step must accept its own
// default postures (`openmaster calibrate wrist-breakaway` without --postures refused them).
TEST(CalibrateWristBreakaway, AcceptsTheShippedTablesPosturesAtPlusMinusHalfPi) {
  test::SimRig sim(test::SimRig::default_config());
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  WristBreakawayOptions o;
  for (const auto& q : default_wrist_postures()) {
    if (std::max(std::abs(q[0]), std::abs(q[1])) > std::numbers::pi / 2.0) o.postures.push_back(q);
  }
  ASSERT_GE(o.postures.size(), 2U) << "the shipped table has postures at ±1.5708 rad";
  o.postures.resize(2);
  o.breakaway.ramp_a_per_s = 0.4;
  WristBreakawayResult r;
  ASSERT_NO_THROW(r = calibrate_wrist_breakaway(s, o));
  EXPECT_EQ(r.rows.size(), 2U);
  // Past the slack (1e-4 rad) a posture is still refused, naming it.
  o.postures = {{std::numbers::pi / 2.0 + 2e-4, 0.0}};
  try {
    (void)calibrate_wrist_breakaway(s, o);
    ADD_FAILURE() << "a posture 0.2 mrad past pi/2 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("1.57100 rad outside"), std::string::npos) << e.what();
  }
}

TEST(CalibrateWristBreakaway, SeparatesGravityAndFrictionPerPosture) {
  test::SimRig sim(test::SimRig::default_config());
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  WristBreakawayOptions o;
  o.postures = {{0.0, 0.0}, {0.785, 0.0}, {0.0, -0.785}, {-0.6, 0.6}};
  o.breakaway.ramp_a_per_s = 0.4;
  const auto r = calibrate_wrist_breakaway(s, o);
  std::printf("%s", r.summary().c_str());
  ASSERT_EQ(r.rows.size(), o.postures.size());
  for (const auto& row : r.rows) {
    const WristTruth t = wrist_truth(sim.world(), sim.arm(), row.point.q_rad);
    for (std::size_t k = 0; k < 2; ++k) {
      std::printf("  q=(%+.2f,%+.2f) q%zu: i_g %+.4f (truth %+.4f)  i_f %.4f (truth %.4f)\n",
                  row.point.q_rad[0], row.point.q_rad[1], k + 7, row.i_g_a[k], t.i_g[k],
                  row.i_f_a[k], t.i_f[k]);
      EXPECT_NEAR(row.i_f_a[k], t.i_f[k], 0.10 * t.i_f[k]);
      // Gravity within 10 % of its value, or of the break-away current where it is near zero.
      EXPECT_NEAR(row.i_g_a[k], t.i_g[k], 0.10 * std::max(std::abs(t.i_g[k]), t.i_f[k]));
    }
  }
  leader::LeaderConfig c = base_config();
  r.apply(c);
  EXPECT_EQ(c.wrist.breakaway.size(), o.postures.size());
  EXPECT_NO_THROW(leader::validate(c, "test"));
}

// Oracle: S_g, τ_b that best map the model gravity onto the torque the drive must be commanded
// (true gravity / drive scale) over the postures the step visits.
void oracle_gravity(sim::LeaderWorld& w, int arm, const std::vector<devices::ArmVector>& postures,
                    double sweep, devices::ArmVector& S, devices::ArmVector& b) {
  const auto& nom = w.nominal_chain();
  const auto& tru = w.true_chain(arm);
  model::Workspace wn(nom), wt(tru);
  model::VectorX q = model::VectorX::Zero(sim::kRigArmDof), gn(sim::kRigArmDof),
                 gt(sim::kRigArmDof);
  const auto q0 = w.q(arm);
  q[6] = q0[6];
  q[7] = q0[7];
  std::array<double, 6> sxx{}, sx{}, sxy{}, sy{};
  int n = 0;
  for (const auto& p : postures) {
    for (int k = -4; k <= 4; ++k) {
      for (int j = 0; j < 6; ++j) q[j] = p[static_cast<std::size_t>(j)] + sweep * k / 4.0;
      model::gravity(nom, wn, q, gn);
      model::gravity(tru, wt, q, gt);
      ++n;
      for (std::size_t j = 0; j < 6; ++j) {
        const double x = gn[static_cast<int>(j)],
                     y = gt[static_cast<int>(j)] / w.drive_scale(arm)[j];
        sxx[j] += x * x;
        sx[j] += x;
        sxy[j] += x * y;
        sy[j] += y;
      }
    }
  }
  for (std::size_t j = 0; j < 6; ++j) {
    const double det = n * sxx[j] - sx[j] * sx[j];
    S[j] = (n * sxy[j] - sx[j] * sy[j]) / det;
    b[j] = (sy[j] - S[j] * sx[j]) / n;
  }
}

// The step's S_g and tau_b against the oracle's S, b over the same postures: S_g within 5 % where
// the scale was identified, tau_b within 0.03 N·m (the calibration issue's tolerances), and J2
// and J3, which carry the arm's weight, identified.
void expect_matches_oracle(const ArmGravityResult& r, const devices::ArmVector& S,
                           const devices::ArmVector& b) {
  for (std::size_t j = 0; j < 6; ++j) {
    std::printf("  J%zu: S_g %.3f (truth %.3f)  tau_b %+.3f (truth %+.3f)\n", j + 1, r.S_g[j], S[j],
                r.tau_b_nm[j], b[j]);
    if (r.scale_identified[j]) {
      EXPECT_NEAR(r.S_g[j], S[j], 0.05 * std::abs(S[j])) << "J" << j + 1;
    }
    EXPECT_NEAR(r.tau_b_nm[j], r.scale_identified[j] ? b[j] : 0.0, 0.03) << "J" << j + 1;
  }
  EXPECT_TRUE(r.scale_identified[1]);
  EXPECT_TRUE(r.scale_identified[2]);
}

TEST(CalibrateArmGravity, RecoversScaleAndBiasPerJoint) {
  test::SimRig sim(test::SimRig::default_config());
  std::vector<std::string> log;
  Session s(sim.rig(&log), base_config(), {}, OPENMASTER_SOURCE_DIR);
  s.hold_arm_here();
  s.run_for(0.5);
  ArmGravityOptions o;
  o.postures = 8;
  const devices::ArmVector centre = s.arm().q_rad;
  const auto r = calibrate_arm_gravity(s, o);
  std::printf("%s", r.summary().c_str());
  devices::ArmVector S{}, b{};
  oracle_gravity(sim.world(), sim.arm(), arm_gravity_postures(centre, o), o.sweep_rad, S, b);
  expect_matches_oracle(r, S, b);
  EXPECT_FALSE(r.scale_identified[0]);  // J1: vertical axis, no gravity
}

// Guided postures: the simulated person brings the floating arm to each target and holds it, the
// step takes the posture once it is still, holds it, and sweeps around it after the person let
// go. The fit matches the oracle over the shown targets (the person reaches them within the
// impedance's error), as the commanded postures do.
TEST(CalibrateArmGravity, GuidedPosturesRecoverScaleAndBiasAsCommandedOnesDo) {
  test::SimRig sim(test::SimRig::default_config());
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  s.hold_arm_here();
  s.run_for(0.5);
  ArmGravityOptions o;
  o.postures = 5;
  o.guided = true;
  const devices::ArmVector centre = s.arm().q_rad;
  const auto r = calibrate_arm_gravity(s, o);
  std::printf("%s", r.summary().c_str());
  const auto targets = arm_gravity_postures(centre, o);
  // Per posture: take the arm where it is, bring it to the target, let go; then the way back.
  ASSERT_EQ(sim.targets.size(), 2 * (targets.size() + 1));
  for (std::size_t k = 0; k < targets.size(); ++k) EXPECT_EQ(sim.targets[2 * k + 1], targets[k]);
  EXPECT_EQ(sim.targets.back(), centre);
  int guides = 0, releases = 0;
  for (Action a : sim.requests) {
    guides += a == Action::kGuideArm ? 1 : 0;
    releases += a == Action::kReleaseAll ? 1 : 0;
  }
  EXPECT_EQ(guides, 2 * (o.postures + 1));
  EXPECT_EQ(releases, o.postures);  // no "let go, it moves through all postures" prompt
  // Where the person left the arm at the end: near the start posture.
  for (std::size_t j = 0; j < 6; ++j) {
    EXPECT_NEAR(s.arm().q_rad[j], centre[j], o.guided_tolerance_rad) << "J" << j + 1;
  }
  devices::ArmVector S{}, b{};
  oracle_gravity(sim.world(), sim.arm(), targets, o.sweep_rad, S, b);
  expect_matches_oracle(r, S, b);
}

// A person who does not bring the arm within the tolerance is asked again, then the step aborts
// naming the joint, and nothing is fitted.
TEST(CalibrateArmGravity, AGuidedPostureNotReachedAbortsNamingTheJoint) {
  test::SimRig sim(test::SimRig::default_config());
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  s.hold_arm_here();
  s.run_for(0.5);
  ArmGravityOptions o;
  o.postures = 3;
  o.guided = true;
  o.guided_tolerance_rad = 1e-5;  // no person holds an arm that still
  o.still_wait_s = 0.5;
  o.guided_attempts = 2;
  try {
    (void)calibrate_arm_gravity(s, o);
    ADD_FAILURE() << "an unreached posture was accepted";
  } catch (const Aborted& e) {
    const std::string what = e.what();
    std::printf("%s\n", what.c_str());
    EXPECT_NE(what.find("Posture 1/3 not reached after 2 attempts"), std::string::npos) << what;
    EXPECT_NE(what.find("from its target"), std::string::npos) << what;
  }
  EXPECT_EQ(sim.targets.size(), 3u);  // taken, then asked twice
}

TEST(CalibrateGrasp, FindsSignSeamAndResolution) {
  auto cfg = test::SimRig::default_config();
  cfg.grasp.zero_deg = {350.0, 120.0};  // right hand opens at 350°: closing crosses the seam
  test::SimRig sim(cfg);
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  GraspOptions o;
  o.measure_s = 0.3;
  const auto r = calibrate_grasp(s, o);
  std::printf("%s", r.summary().c_str());
  EXPECT_TRUE(r.seam_crossed);
  EXPECT_NEAR(std::abs(r.travel_deg), 19.53, 0.2);
  EXPECT_NEAR(r.resolution_percent_per_count, 0.45, 0.01);
  // The written config normalises the sensor: open → 0, closed → 1.
  leader::GraspNormalizer gn(r.config);
  devices::GraspSample g;
  for (double lever : {0.0, 19.53, 9.765}) {
    sim.world().set_grasp_lever_deg(sim.arm(), lever);
    sim.scheduler().run_for(50'000'000);
    ASSERT_TRUE(sim.console().grasp(sim.arm()).read(g));
    const auto& st = gn.update(g, true, sim.clock().now_ns());
    EXPECT_TRUE(st.ok);
    EXPECT_NEAR(st.grasp, lever / 19.53, 0.01);
  }
}

TEST(CalibrateGrasp, RefusesLeversThatDidNotMove) {
  test::SimRig sim(test::SimRig::default_config());
  sim.closed_lever_deg = 1.0;
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  EXPECT_THROW((void)calibrate_grasp(s, {}), Aborted);
}

TEST(CalibratePedal, SeesThePressAndPolarity) {
  test::SimRig sim(test::SimRig::default_config());
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  PedalOptions o;
  o.timeout_s = 1.0;
  const auto r = calibrate_pedal(s, o);
  EXPECT_FALSE(r.inverted);
  EXPECT_FALSE(r.key_code.has_value());
  EXPECT_LT(r.press_to_edge_s, 0.2);
}

// --- The same steps through the real drivers and the protocol emulators ----------------------

sim::EmulatedConsoleConfig emulated_config(uint64_t seed = 1) {
  sim::EmulatedConsoleConfig ec;
  ec.console = test::SimRig::default_config(seed);
  core::apply_file(ec.devices,
                   std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_emulated.yaml");
  return ec;
}

TEST(EmulatedCalibration, WristCurrentThroughTheMf4005Protocol) {
  test::SimRig sim(emulated_config(), sim::kArmRight);
  ASSERT_TRUE(sim.cal_rig().emulated());
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  WristCurrentOptions o;
  o.settle_s = 0.1;
  o.measure_s = 0.2;
  const auto r = calibrate_wrist_current(s, o);
  const double truth = sim.world().config().wrist_motor.delivered_ratio;
  std::printf("emulated: %s", r.summary().c_str());
  EXPECT_NEAR(r.ratio, truth, 0.02 * truth);
  EXPECT_LT(r.ratio_spread, 0.03);
}

TEST(EmulatedCalibration, WristKtAndBreakawayThroughTheDrivers) {
  test::SimRig sim(emulated_config(), sim::kArmRight);
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  WristKtOptions ko;
  ko.repeats = 1;
  ko.breakaway.ramp_a_per_s = 0.4;
  ko.current_ratio = sim.world().config().wrist_motor.delivered_ratio;
  const auto kt = calibrate_wrist_kt(s, ko);
  std::printf("emulated: %s", kt.summary().c_str());
  const double kt_truth = sim.world().config().wrist_motor.kt_nm_per_a;
  EXPECT_NEAR(kt.kt_nm_per_a, kt_truth, 0.05 * kt_truth);

  WristBreakawayOptions bo;
  bo.postures = {{0.0, 0.0}, {0.785, -0.785}};
  bo.breakaway.ramp_a_per_s = 0.4;
  const auto r = calibrate_wrist_breakaway(s, bo);
  std::printf("emulated: %s", r.summary().c_str());
  ASSERT_EQ(r.rows.size(), bo.postures.size());
  for (const auto& row : r.rows) {
    const WristTruth t = wrist_truth(sim.world(), sim.arm(), row.point.q_rad);
    for (std::size_t k = 0; k < 2; ++k) {
      EXPECT_NEAR(row.i_f_a[k], t.i_f[k], 0.10 * t.i_f[k]);
      EXPECT_NEAR(row.i_g_a[k], t.i_g[k], 0.10 * std::max(std::abs(t.i_g[k]), t.i_f[k]));
    }
  }
}

TEST(EmulatedCalibration, ArmGravityThroughThePiperProtocol) {
  test::SimRig sim(emulated_config(), sim::kArmRight);
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  s.hold_arm_here();
  s.run_for(0.5);
  ArmGravityOptions o;
  o.postures = 8;
  const devices::ArmVector centre = s.arm().q_rad;
  const auto r = calibrate_arm_gravity(s, o);
  std::printf("emulated: %s", r.summary().c_str());
  devices::ArmVector S{}, b{};
  oracle_gravity(sim.world(), sim.arm(), arm_gravity_postures(centre, o), o.sweep_rad, S, b);
  expect_matches_oracle(r, S, b);
}

TEST(EmulatedCalibration, GraspOverTheSerialLinkAndPedalOverEvdev) {
  auto ec = emulated_config();
  ec.console.grasp.zero_deg = {350.0, 120.0};  // closing the right lever crosses the seam
  test::SimRig sim(ec, sim::kArmRight);
  Session s(sim.rig(), base_config(), {}, OPENMASTER_SOURCE_DIR);
  GraspOptions go;
  go.measure_s = 0.3;
  const auto g = calibrate_grasp(s, go);
  std::printf("emulated: %s", g.summary().c_str());
  EXPECT_TRUE(g.seam_crossed);
  EXPECT_NEAR(std::abs(g.travel_deg), 19.53, 0.2);
  EXPECT_NEAR(g.resolution_percent_per_count, 0.45, 0.01);
  PedalOptions po;
  po.timeout_s = 1.0;
  const auto p = calibrate_pedal(s, po);
  EXPECT_FALSE(p.inverted);
  EXPECT_LT(p.press_to_edge_s, 0.2);
}

}  // namespace
}  // namespace openmaster::calibration
