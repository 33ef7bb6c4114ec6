#pragma once
// A whole simulated bimanual teleoperation session: the simulated console (MuJoCo leader rig,
// operator model, simulated devices) under the real operator-side controllers, master states
// crossing a link to two endpoint adapters and RCM controllers driving the simulated dual-FR3
// follower, everything on one lockstep scheduler and recorded to one MCAP file.
//
// The console side and the follower side exchange only MasterState bytes (and nothing else) over
// link::InprocChannel, exactly the bytes that go over DDS.

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/envelope.hpp"
#include "follower/follower_config.hpp"
#include "leader/config.hpp"
#include "link/fault_stage.hpp"
#include "live/live_ui.hpp"
#include "session/console_side.hpp"
#include "session/operator_timeline.hpp"
#include "session/page_control.hpp"
#include "session/practice_operator.hpp"
#include "session/slot_monitor.hpp"
#include "sim/follower_world.hpp"
#include "sim/operator_model.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::session {

// The operator's base configuration of the session commands: the procedure script (what the
// procedure scenario plays; the other scenarios set their segments' scripts).
inline sim::OperatorConfig procedure_operator() {
  sim::OperatorConfig c;
  c.script = sim::OperatorScript::kProcedure;
  return c;
}

// Everything a session can be told in YAML (`--config FILE`); every section optional.
struct SimSessionConfig {
  sim::SimConsoleConfig console;
  sim::FollowerWorldConfig follower_world;
  follower::FollowerConfig follower;  // adapter, rcm, instrument.mount_roll; arm geometry is
                                      // derived from the follower world
  leader::LeaderConfig right = leader::default_leader_config(leader::Side::kRight);
  leader::LeaderConfig left = leader::default_leader_config(leader::Side::kLeft);
  sim::OperatorConfig operator_model = procedure_operator();  // base of every scripted segment
  PracticeOperatorConfig practice_operator;  // the practice scenario's scripted operator
  ArmCalibration calibration = ArmCalibration::kOracle;  // Eq. 1 parameters: of this simulated unit
                                                         // (oracle) or as given in right/left.arm
  double link_latency_s = 0.0002;                        // one-way console → follower latency, s
  double bench_segment_s = 40.0;                         // length of each bench motion, s
  double follower_record_rate_hz = 500.0;                // follower_state recording rate, Hz
  // Link faults injected between the console's MasterState output and the adapters (both
  // hands; `--inject SPEC`, link/fault_stage.hpp). Off by default. Each hand's stage is seeded
  // from link_fault.seed, the session seed and the hand, so a session is deterministic.
  link::FaultConfig link_fault;
  template <class V>
  void visit(V& v) {
    v("console", console);
    v("follower_world", follower_world);
    v("follower", follower);
    v("right", right);
    v("left", left);
    v("operator", operator_model);
    v("practice_operator", practice_operator);
    v.choice("calibration", calibration,
             {{"oracle", ArmCalibration::kOracle}, {"config", ArmCalibration::kConfig}});
    v("link_latency_s", link_latency_s);
    v("bench_segment_s", bench_segment_s);
    v("follower_record_rate_hz", follower_record_rate_hz);
    v("link_fault", link_fault);
  }
};

struct SimSessionOptions {
  Scenario scenario = Scenario::kBench;
  double duration_s = 0.0;  // 0: the scenario's own length
  uint64_t seed = 1;
  bool realtime = false;         // pace to wall clock
  double follower_tau_s = -1.0;  // < 0: from config; 0: fast response
  std::filesystem::path out_dir;
  std::string source_dir;
  SimSessionConfig config;
  bool progress = true;
  // --ui: the session streams every recorded channel to this live view, applies the page's
  // commands (engage/release/disable/e-stop/scale per hand, hands-on input through the
  // simulated operator) and is paced to the wall clock. Not owned; started by the session.
  live::LiveUi* live = nullptr;
  const std::atomic<bool>* stop = nullptr;  // set to end the session early (e.g. SIGINT)
  // Safety-envelope overrides the config file asked for (session/safety_envelope.hpp); recorded
  // in the MCAP metadata ("unsafe_overrides").
  std::vector<core::UnsafeOverride> unsafe_overrides;
};

// What the page did to one hand (counts), reported in the summary.
struct SimSessionResult {
  std::filesystem::path recording;
  double simulated_s = 0.0;
  double wall_s = 0.0;
  double realtime_factor = 0.0;
  int64_t missed_deadlines = 0;  // console 200 Hz and follower 1 kHz cycles that ran off-slot
  // The same per loop (console 200 Hz, follower 1 kHz); overruns = episodes of lateness (a run
  // of consecutive late cycles counts once); max_late_ms = the largest wall-clock lag behind
  // the paced schedule (paced sessions only).
  std::array<int64_t, 2> missed_by_loop{};
  std::array<int64_t, 2> overruns_by_loop{};
  std::array<double, 2> max_late_ms_by_loop{};
  // Paced sessions: the distribution of each loop's wake-up lateness (p50/p99/max relative to the
  // run's earliest wake, SlotMonitor::lateness()).
  std::array<LatenessFigures, 2> lateness_by_loop{};
  uint64_t recorded = 0;
  uint64_t record_dropped = 0;
  uint64_t link_published = 0;
  uint64_t link_delivered = 0;
  link::FaultStats link_faults;       // summed over both hands' fault stages (zero when off)
  uint64_t link_fault_in_flight = 0;  // copies still inside the stages at the end
  double follower_lag_s = 0.0;        // configured target response (τ + dead time), s
  // Per hand (right, left): the adapter's alignment A = R_FW (row-major) and motion scale s.
  std::array<std::array<double, 9>, 2> alignment_F_W{};
  std::array<double, 2> scale{};
  std::array<LiveHandStats, 2> live{};
  // The practice scenario's scripted operator, per hand (what it did; practice_ran false when it
  // did not run).
  bool practice_ran = false;
  std::array<PracticeOperatorTruth, 2> practice{};
};

SimSessionResult run_sim_session(const SimSessionOptions& options);

}  // namespace openmaster::session
