// Closed loop through the real drivers and the protocol emulators: both hands' leader::ConsoleHand
// run at 200 Hz on PiperArm / Mf4005Motor / GraspSerial / EvdevPedal, which talk the real bytes to
// the emulators (virtual CAN, pty, pipe) backed by the MuJoCo leader rig, for 60 s of simulated
// time under the seeded operator model. The same session is run on the simulated devices
// (SimConsole) directly, and the two are compared.
//
// Tolerances (what the byte path legitimately changes):
//  - PiPER τ_ff travels as a 12-bit code (S-V1.8-8): the decoded torque equals the commanded one
//    within half a code step (32/4095 N·m × the joint's divisor), checked at every cycle;
//  - MF4005 replies answer the previous cycle's request, so the wrist feedback the controller
//    sees is one cycle (5 ms) older than on the simulated devices; the current is sent in
//    33/4096 A steps, angles come from a 16-bit encoder instead of the 0.01° multi-turn value;
//  - the grasp line carries 2 decimals of the 12-bit AS5600 angle;
//  - pedal edges are stamped when the driver reads them (the next control cycle), not at the
//    physics tick of the edge.
// Bounds: each difference from the direct run within 3× of its measured value (per arm; the run
// is deterministic: simulated time, seeded operator and rig, so the margin covers changes in the
// code, not run-to-run noise). Measured (seed 11, procedure script, 60 s; arm 0 / arm 1):
// tool point 0.0377 / 0.0330 mm RMS (estimate 0.0387 / 0.0343 mm), wrist 0.00285 / 0.00258 rad,
// τ_ff 0.00113 / 0.000737 N·m, grasp 7.82e-5 / 7.11e-5, clutch identical on every cycle (22
// pedal edges), no frame lost.

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "leader/config.hpp"
#include "leader/console_hand.hpp"
#include "sim/emulated_rig.hpp"
#include "sim/leader_oracle.hpp"
#include "sim/operator_model.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::sim {
namespace {

constexpr int64_t kCyclePeriodNs = 5'000'000;  // 200 Hz
constexpr double kDurationS = 60.0;

struct CycleRecord {
  std::array<core::Vec3, kRigArms> p_true{};  // physical tool point, W, m
  std::array<core::Vec3, kRigArms> p_est{};   // ConsoleHand's estimate, W, m
  std::array<devices::ArmVector, kRigArms> tau_ff{};
  std::array<std::array<double, 2>, kRigArms> q_w{};
  std::array<double, kRigArms> grasp{};
  std::array<uint8_t, kRigArms> clutch{};
  std::array<uint8_t, kRigArms> flags{};
};

struct RunResult {
  std::vector<CycleRecord> cycles;
  double max_tau_code_error_nm = 0.0;  // emulated only: |decoded − commanded| / allowed
  double max_tau_code_ratio = 0.0;
  int64_t flag_failures = 0;  // cycles after warm-up with a master-sample flag missing
  uint8_t missing_flags = 0;
  int64_t alloc_cycles = 0;  // cycles checked for allocations
  int64_t allocations = 0;
};

OperatorConfig operator_config() {
  OperatorConfig op;
  op.seed = 11;
  op.script = OperatorScript::kProcedure;
  op.duration_s = kDurationS;
  op.clutch_rate_per_min = 6.0;  // a few releases within the minute
  op.grip_rate_per_min = 12.0;
  return op;
}

std::array<leader::LeaderConfig, kRigArms> leader_configs(const LeaderWorld& world,
                                                          const SimGraspConfig& world_grasp,
                                                          double lever_travel_deg) {
  std::array<leader::LeaderConfig, kRigArms> out{
      leader::default_leader_config(leader::Side::kRight),
      leader::default_leader_config(leader::Side::kLeft)};
  for (int a = 0; a < kRigArms; ++a) {
    auto& lc = out[static_cast<std::size_t>(a)];
    const auto& placement = world.config().arms[static_cast<std::size_t>(a)];
    lc.placement.base_xyz_m = placement.base_xyz_m;
    lc.placement.base_rpy_rad = placement.base_rpy_rad;
    lc.model = world.config().chain;
    const ArmCalibration cal = oracle_arm_calibration(world, a, placement.q0_rad);
    lc.arm.gravity_scale = cal.gravity_scale;
    lc.arm.bias_torque_nm = cal.bias_torque_nm;
    // Grasp: the rig's AS5600 reads zero_deg at lever open and turns sign·gear per lever degree.
    const SimGraspConfig& g = world_grasp;
    lc.grasp.sign = g.sign;
    lc.grasp.open_deg = g.sign * g.zero_deg[static_cast<std::size_t>(a)];
    lc.grasp.closed_deg = lc.grasp.open_deg + g.gear_ratio * lever_travel_deg;
  }
  return out;
}

// One 60-s session of both hands on `console`'s devices; `after_cycle` sees each cycle.
template <class Console, class AfterCycle>
RunResult run_session(Console& console, core::SimClock& clock, const SchedulerConfig& sc,
                      const SimGraspConfig& grasp_model, AfterCycle&& after_cycle) {
  LockstepScheduler scheduler(clock, sc);
  OperatorModel op(console.world(), operator_config());
  op.attach(scheduler);
  console.attach(scheduler);
  const auto cfg = leader_configs(console.world(), grasp_model, operator_config().lever_travel_deg);
  ConsoleDevices dev = console.devices();
  std::vector<std::unique_ptr<leader::ConsoleHand>> hands;
  for (std::size_t a = 0; a < kRigArms; ++a) {
    hands.push_back(std::make_unique<leader::ConsoleHand>(
        cfg[a], OPENMASTER_SOURCE_DIR,
        leader::ConsoleHandDevices{
            dev.arm[a], {dev.wrist[a][0], dev.wrist[a][1]}, dev.grasp[a], dev.pedal[a]}));
  }
  for (auto& h : hands) h->activate();
  op.start(clock.now_ns());
  RunResult r;
  r.cycles.reserve(static_cast<std::size_t>(kDurationS * 200.0) + 2);
  const int64_t t0 = clock.now_ns();
  scheduler.add_node("console", kCyclePeriodNs, [&](int64_t now) {
    CycleRecord rec;
    const bool check_alloc = now - t0 > core::s_to_ns(1.0) && r.alloc_cycles < 400;
    int64_t allocations = 0;
    for (std::size_t a = 0; a < kRigArms; ++a) {
      {
        test::AllocGuard guard;
        (void)hands[a]->cycle(now);
        allocations += guard.allocations();
      }
      const leader::MasterSample& s = hands[a]->sample();
      rec.p_true[a] = console.world().X_WT(static_cast<int>(a)).translation();
      rec.p_est[a] = hands[a]->X_WT().translation();
      rec.tau_ff[a] = hands[a]->arm_command().tau_ff_nm;
      rec.q_w[a] = hands[a]->wrist_joint_rad();
      rec.grasp[a] = s.grasp;
      rec.clutch[a] = s.clutch;
      rec.flags[a] = s.flags;
      constexpr uint8_t kAll = leader::sample_flags::kValid | leader::sample_flags::kWristOk |
                               leader::sample_flags::kGraspOk | leader::sample_flags::kArmOk;
      if (now - t0 > core::s_to_ns(0.5) && (s.flags & kAll) != kAll) {
        ++r.flag_failures;
        r.missing_flags |= static_cast<uint8_t>(kAll & ~s.flags);
      }
    }
    if (check_alloc) {
      ++r.alloc_cycles;
      r.allocations += allocations;
    }
    after_cycle(hands, r);
    r.cycles.push_back(rec);
  });
  scheduler.run_for(core::s_to_ns(kDurationS));
  for (auto& h : hands) h->deactivate();
  return r;
}

double rms_distance(const RunResult& a, const RunResult& b, int arm, bool estimated) {
  const std::size_t n = std::min(a.cycles.size(), b.cycles.size());
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& pa = estimated ? a.cycles[i].p_est : a.cycles[i].p_true;
    const auto& pb = estimated ? b.cycles[i].p_est : b.cycles[i].p_true;
    s += (pa[static_cast<std::size_t>(arm)] - pb[static_cast<std::size_t>(arm)]).squaredNorm();
  }
  return std::sqrt(s / static_cast<double>(n));
}

double path_length(const RunResult& a, int arm) {
  double len = 0.0;
  for (std::size_t i = 1; i < a.cycles.size(); ++i) {
    len += (a.cycles[i].p_true[static_cast<std::size_t>(arm)] -
            a.cycles[i - 1].p_true[static_cast<std::size_t>(arm)])
               .norm();
  }
  return len;
}

TEST(EmulatedClosedLoop, SixtySecondsThroughDriversAndEmulatorsMatchDirectSimulation) {
  const devices::DevicesConfig devices_cfg = [] {
    devices::DevicesConfig d;
    core::apply_file(d, std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_emulated.yaml");
    return d;
  }();

  // Direct: ConsoleHand on the simulated devices.
  core::SimClock clock_direct;
  SimConsoleConfig sc;
  SimConsole direct(sc, clock_direct, OPENMASTER_SOURCE_DIR);
  const RunResult d =
      run_session(direct, clock_direct, sc.scheduler, sc.grasp, [](auto&, RunResult&) {});

  // Emulated: ConsoleHand on the real drivers, emulators backed by the same (seeded) rig.
  core::SimClock clock_emu;
  EmulatedConsoleConfig ec;
  ec.console = sc;
  ec.devices = devices_cfg;
  EmulatedConsole emu(ec, clock_emu, OPENMASTER_SOURCE_DIR);
  int64_t short_cycles = 0;
  uint64_t last_missed = 0;
  const RunResult e =
      run_session(emu, clock_emu, sc.scheduler, sc.grasp, [&](auto& hands, RunResult& r) {
        emu.account_cycle();
        const uint64_t missed = emu.link_stats().missed();
        if (missed != last_missed) ++short_cycles;
        last_missed = missed;
        // What the emulated drives decoded vs what the controller commanded, this cycle.
        for (int a = 0; a < kRigArms; ++a) {
          const auto& hand = *hands[static_cast<std::size_t>(a)];
          if (hand.arm_status().state != leader::ArmState::kActive) continue;
          const devices::ArmVector decoded = emu.arm_emulator(a).commanded_tau_ff_nm();
          const devices::PiperArm& drv = emu.arm(a);
          for (std::size_t j = 0; j < 6; ++j) {
            const double lim = std::min(drv.config().torque_limit_nm[j],
                                        drv.codec().physical_limit_nm(static_cast<int>(j)));
            const double want = std::clamp(hand.arm_command().tau_ff_nm[j], -lim, lim);
            const double half_step = 0.5 * 2.0 * drv.codec().wire_torque_limit() /
                                     (std::ldexp(1.0, drv.codec().torque_bits()) - 1.0) *
                                     drv.codec().torque_divisor[j];
            const double err = std::abs(decoded[j] - want);
            r.max_tau_code_error_nm = std::max(r.max_tau_code_error_nm, err);
            r.max_tau_code_ratio = std::max(r.max_tau_code_ratio, err / half_step);
          }
        }
      });

  const EmulatedLinkStats& ls = emu.link_stats();
  ASSERT_EQ(d.cycles.size(), e.cycles.size());
  EXPECT_EQ(static_cast<int64_t>(e.cycles.size()), static_cast<int64_t>(kDurationS * 200.0));
  // No missed frames: every frame the emulators sent was decoded, every cycle brought a full
  // PiPER feedback set (≥ 10 frames) and a reply per wrist axis, every grasp line was parsed.
  EXPECT_EQ(ls.cycles, static_cast<int64_t>(kDurationS * 200.0));
  EXPECT_EQ(ls.missed(), 0U);
  EXPECT_EQ(short_cycles, 0);
  EXPECT_EQ(ls.arm_short_cycles, 0);
  EXPECT_EQ(ls.wrist_short_cycles, 0);
  EXPECT_EQ(ls.grasp_timeouts, 0U);
  EXPECT_EQ(ls.grasp_lines, ls.grasp_samples);
  EXPECT_GE(ls.arm_frames_sent, static_cast<uint64_t>(2 * 12000 * 10));  // 2 arms × 200 Hz × 10
  EXPECT_NEAR(static_cast<double>(ls.grasp_lines), 2 * 167.0 * kDurationS, 2 * 167.0 * 0.1);
  EXPECT_GE(ls.pedal_edges, 4U);
  EXPECT_EQ(ls.arm_frames_bad + ls.wrist_replies_bad + ls.can_overruns, 0U);
  EXPECT_EQ(e.flag_failures, 0) << "missing sample flags 0x" << std::hex << int{e.missing_flags};
  EXPECT_EQ(d.flag_failures, 0) << "missing sample flags 0x" << std::hex << int{d.missing_flags};
  // Commanded torques arrive within quantisation.
  EXPECT_LE(e.max_tau_code_ratio, 1.001)
      << "max |decoded − commanded| " << e.max_tau_code_error_nm << " N·m";
  // The 200 Hz cycle through the drivers (and the synchronous emulators behind them) allocates
  // nothing.
  EXPECT_GT(e.alloc_cycles, 100);
  EXPECT_EQ(e.allocations, 0);

  // Same session: trajectories, grasp and clutch match the direct run.
  for (int a = 0; a < kRigArms; ++a) {
    const double rms_true = rms_distance(d, e, a, false);
    const double rms_est = rms_distance(d, e, a, true);
    double tau_sq = 0.0, grasp_sq = 0.0, wrist_sq = 0.0;
    int clutch_diff = 0;
    const auto ai = static_cast<std::size_t>(a);
    for (std::size_t i = 0; i < d.cycles.size(); ++i) {
      for (std::size_t j = 0; j < 6; ++j) {
        const double dt = d.cycles[i].tau_ff[ai][j] - e.cycles[i].tau_ff[ai][j];
        tau_sq += dt * dt;
      }
      for (std::size_t k = 0; k < 2; ++k) {
        const double dw = d.cycles[i].q_w[ai][k] - e.cycles[i].q_w[ai][k];
        wrist_sq += dw * dw;
      }
      const double dg = d.cycles[i].grasp[ai] - e.cycles[i].grasp[ai];
      grasp_sq += dg * dg;
      if (d.cycles[i].clutch[ai] != e.cycles[i].clutch[ai]) ++clutch_diff;
    }
    const double n = static_cast<double>(d.cycles.size());
    const double tau_rms = std::sqrt(tau_sq / (6.0 * n));
    const double wrist_rms = std::sqrt(wrist_sq / (2.0 * n));
    const double grasp_rms = std::sqrt(grasp_sq / n);
    std::printf(
        "arm %d: path %.3f m, tool point RMS diff %.3g mm (estimate %.3g mm), wrist RMS %.3g rad, "
        "tau_ff RMS diff %.3g N·m, grasp RMS %.3g, clutch differs on %d cycles\n",
        a, path_length(d, a), rms_true * 1e3, rms_est * 1e3, wrist_rms, tau_rms, grasp_rms,
        clutch_diff);
    // Per arm {arm 0, arm 1}; measured value and margin beside each bound.
    // tool point: measured 0.0377 / 0.0330 mm → 0.10 / 0.09 mm (2.7× / 2.7×)
    constexpr std::array<double, kRigArms> kToolRms_m{0.10e-3, 0.09e-3};
    // estimated tool point: measured 0.0387 / 0.0343 mm → 0.11 / 0.10 mm (2.8× / 2.9×)
    constexpr std::array<double, kRigArms> kEstimateRms_m{0.11e-3, 0.10e-3};
    // grasp: measured 7.82e-5 / 7.11e-5 → 2.2e-4 / 2.0e-4 (2.8× / 2.8×)
    constexpr std::array<double, kRigArms> kGraspRms{2.2e-4, 2.0e-4};
    // wrist (one-cycle-older MF4005 replies): measured 0.00285 / 0.00258 rad → 0.008 / 0.0075 rad
    // (2.8× / 2.9×)
    constexpr std::array<double, kRigArms> kWristRms_rad{0.008, 0.0075};
    // τ_ff (Eq. 1 torque follows the matching trajectory): measured 0.00113 / 0.000737 N·m →
    // 0.003 / 0.002 N·m (2.7× / 2.7×)
    constexpr std::array<double, kRigArms> kTauRms_nm{0.003, 0.002};
    EXPECT_GT(path_length(d, a), 0.2) << "the operator must actually move the arm";
    EXPECT_LT(rms_true, kToolRms_m[ai]);
    EXPECT_LT(rms_est, kEstimateRms_m[ai]);
    EXPECT_LT(grasp_rms, kGraspRms[ai]);
    EXPECT_LT(wrist_rms, kWristRms_rad[ai]);
    EXPECT_LT(tau_rms, kTauRms_nm[ai]);
    // Clutch: measured 0 differing cycles (of 12000, 22 edges) → 0. The pedal emulator's edge is
    // read by the driver in the control cycle the simulated pedal reports it in; a one-cycle lag
    // per edge would show as up to pedal_edges cycles, and fails here.
    EXPECT_EQ(clutch_diff, 0);
  }
  std::printf(
      "link: %lld cycles, PiPER frames %llu sent / %llu decoded, MF4005 replies %llu / %llu, "
      "grasp lines %llu / %llu parsed, pedal edges %llu, missed %llu; max τ code error %.5f N·m "
      "(%.2f of half a step)\n",
      static_cast<long long>(ls.cycles), static_cast<unsigned long long>(ls.arm_frames_sent),
      static_cast<unsigned long long>(ls.arm_frames_decoded),
      static_cast<unsigned long long>(ls.wrist_replies_sent),
      static_cast<unsigned long long>(ls.wrist_replies_decoded),
      static_cast<unsigned long long>(ls.grasp_lines),
      static_cast<unsigned long long>(ls.grasp_samples),
      static_cast<unsigned long long>(ls.pedal_edges), static_cast<unsigned long long>(ls.missed()),
      e.max_tau_code_error_nm, e.max_tau_code_ratio);
}

}  // namespace
}  // namespace openmaster::sim
