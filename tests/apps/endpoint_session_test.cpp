// Three processes over DDS on loopback (issue 21): `openmaster console --transport dds` →
// `openmaster follower --endpoint ros2_joint|crtk` → `openmaster robot-sim --endpoint
// ros2_joint|crtk` (the simulated dual FR3 as an external robot: JointState commands in,
// JointState out; or CRTK arms with their own RCM: servo_cp + jaw/servo_jp + state_command in,
// measured_cp + jaw/measured_js + operating_state out), each test on its own DDS domain, every
// process at SCHED_FIFO.
//   1. The bench scenario tracks as the in-process built-in endpoint (`openmaster sim`) does for
//      the same seed: every master state delivered, delay-aligned tip error within 20 %.
//   2. Faults injected in robot-sim (feedback silence, NaN in the feedback, a frozen arm; with
//      crtk also a FAULT state and invalid (stamp 0) poses) each hold the hand with its reason,
//      within 20 ms of its cause, and the hand only follows again after a release and a new
//      engagement; the commands robot-sim got never jump (no command made from unvalidated
//      feedback).
// Timing: a hold or a late hold while the machine itself stalled (MachineStallWatch, as in
// dds_session_test.cpp) is reported and the run repeated once; that run must pass.
// In a Debug tree, set OPENMASTER_CONSOLE_EXE to an optimised `openmaster` for the console.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "analysis/session_reader.hpp"
#include "app_test_support.hpp"

namespace {

namespace fs = std::filesystem;
using openmaster::app_test::load;
using openmaster::app_test::MachineStallWatch;
using openmaster::app_test::Proc;
using openmaster::app_test::Result;
using openmaster::app_test::run;

struct Event {
  std::string hand, state, reason, endpoint;
  double since_valid_ms = 0, cause_ms = 0;
  int64_t at_ns = 0;
};

std::vector<Event> events(const std::string& log) {
  std::vector<Event> out;
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("event ", 0) != 0) continue;
    std::map<std::string, std::string> kv;
    std::istringstream ls(line.substr(6));
    std::string tok;
    while (ls >> tok) {
      const auto eq = tok.find('=');
      if (eq != std::string::npos) kv[tok.substr(0, eq)] = tok.substr(eq + 1);
    }
    Event e;
    e.hand = kv["hand"];
    e.state = kv["state"];
    e.reason = kv["reason"];
    e.endpoint = kv["endpoint"];
    e.since_valid_ms = std::atof(kv["since_valid_ms"].c_str());
    e.cause_ms = std::atof(kv["cause_ms"].c_str());
    e.at_ns = std::atoll(kv["at_ns"].c_str());
    out.push_back(e);
  }
  return out;
}

// The console's executable: OPENMASTER_EXE, or $OPENMASTER_CONSOLE_EXE (an `openmaster` of an
// optimised tree: in a Debug tree the simulated console cannot keep its 200 Hz in real time).
std::string console_exe() {
  const char* e = std::getenv("OPENMASTER_CONSOLE_EXE");
  return e != nullptr && *e != '\0' ? std::string(e) : std::string(OPENMASTER_EXE);
}

// Runs the console to completion (its output in `log`); the exit code.
int run_console(const std::vector<std::string>& args, const fs::path& log) {
  std::string cmd = "'" + console_exe() + "'";
  for (const auto& a : args) cmd += " '" + a + "'";
  const Result r = run(cmd);
  std::ofstream(log) << r.output;
  return r.exit_code;
}

constexpr int kConsoleRt = 10;
constexpr int kFollowerRt = 20;

class EndpointSession : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() /
           ("openmaster_endpointtest_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    domain_ = std::to_string(1 + (getpid() + static_cast<int>(name.size())) % 99);
    ns_ = "eptest_" + std::to_string(getpid()) + "_" + std::to_string(name.size());
  }
  [[nodiscard]] std::vector<std::string> robot_args(const fs::path& faults) const {
    return {"robot-sim",
            "--endpoint",
            endpoint_,
            "--duration",
            "0",
            "--domain",
            domain_,
            "--rt-priority",
            std::to_string(kFollowerRt),
            "--faults",
            faults.string()};
  }
  [[nodiscard]] std::vector<std::string> follower_args(const fs::path& out) const {
    return {"follower",
            "--endpoint",
            endpoint_,
            "--out",
            out.string(),
            "--duration",
            "0",
            "--domain",
            domain_,
            "--namespace",
            ns_,
            "--rt-priority",
            std::to_string(kFollowerRt)};
  }
  [[nodiscard]] std::vector<std::string> console_args(const std::string& scenario,
                                                      const std::string& duration,
                                                      const std::string& seed) const {
    return {"console",     "--devices",   "sim",           "--scenario",
            scenario,      "--duration",  duration,        "--seed",
            seed,          "--transport", "dds",           "--realtime",
            "--dds-wait",  "60",          "--domain",      domain_,
            "--namespace", ns_,           "--rt-priority", std::to_string(kConsoleRt)};
  }
  void bench_tracks_as_the_builtin_endpoint();
  struct FaultCase;
  // What robot-sim's end report says about the commands it executed: the figure after `key` on
  // the right arm's line must stay below `bound` (a command made from stale or bad feedback, a
  // jump, would show there).
  struct CommandCheck {
    std::string key;
    double bound = 0.0;
    std::string unit;
  };
  void faults_hold_and_need_reengagement(const std::vector<FaultCase>& cases,
                                         const CommandCheck& check);
  fs::path dir_;
  std::string domain_, ns_;
  std::string endpoint_ = "ros2_joint";  // --endpoint of the follower and robot-sim
};

// The worst lateness of the machine's reference loops around a moment (CLOCK_MONOTONIC ns).
double machine_late_ms(const MachineStallWatch& m, int64_t from_ns, int64_t to_ns) {
  return static_cast<double>(m.worst_in(from_ns, to_ns).late_ns) * 1e-6;
}

// A hold timed from the target's motion (a frozen arm), checked in the follower's recording.
struct MotionTimedHold {
  std::string line;
  double moved_m = 0.0;
  int64_t inject_ns = 0, hold_ns = 0;
};

// Each hold must come within 20 ms of the moment the right hand's recorded target had moved
// moved_m past where it was at the injection (or of the injection, if that is later); a later
// hold fails unless the machine stalled then.
void check_motion_timed_holds(const fs::path& mcap, const std::vector<MotionTimedHold>& holds,
                              const MachineStallWatch& machine) {
  if (holds.empty()) return;
  const openmaster::analysis::SessionData d = openmaster::analysis::read_session(mcap);
  const openmaster::analysis::HandData* right = nullptr;
  for (const auto& h : d.hands) {
    if (h.side == "right") right = &h;
  }
  ASSERT_NE(right, nullptr) << mcap;
  const openmaster::analysis::Trajectory& tr = right->target.tip_F;
  for (const MotionTimedHold& h : holds) {
    std::size_t i0 = 0;
    while (i0 + 1 < tr.size() && tr.t_ns[i0 + 1] <= h.inject_ns) ++i0;
    int64_t moved_ns = -1;
    for (std::size_t i = i0; i < tr.size() && tr.t_ns[i] <= h.hold_ns; ++i) {
      if ((tr.p_m[i] - tr.p_m[i0]).norm() > h.moved_m) {
        moved_ns = tr.t_ns[i];
        break;
      }
    }
    EXPECT_GE(moved_ns, 0) << h.line << ": the target had not moved " << h.moved_m
                           << " m before the hold";
    if (moved_ns < 0) continue;
    const double after_ms = static_cast<double>(h.hold_ns - std::max(moved_ns, h.inject_ns)) * 1e-6;
    std::printf(
        "%s: held %.2f ms after the target had moved %.2f mm past its place at the injection "
        "(%.2f ms after the injection)\n",
        h.line.c_str(), after_ms, h.moved_m * 1e3,
        static_cast<double>(h.hold_ns - h.inject_ns) * 1e-6);
    if (after_ms > 20.0) {
      const double m = machine_late_ms(machine, moved_ns - 5'000'000, h.hold_ns + 5'000'000);
      std::printf("late hold: %s: %.2f ms after the motion; machine late %.2f ms\n", h.line.c_str(),
                  after_ms, m);
      if (m < after_ms - 20.0) {
        ADD_FAILURE() << h.line << ": held " << after_ms << " ms after the target moved "
                      << h.moved_m << " m; machine late " << m << " ms";
      }
    }
  }
}

struct BenchRun {
  nlohmann::json analysis;
  std::string flog, rlog;
  std::vector<std::string> holds;  // holds while the console streamed, with the machine's view
  bool machine_explains = true;
};

void run_bench(const EndpointSession& t, const std::vector<std::string>& robot,
               const std::vector<std::string>& follower_a,
               const std::vector<std::string>& console_a, const fs::path& dir,
               const std::string& tag, BenchRun& out) {
  MachineStallWatch machine(kFollowerRt + 1);
  Proc rs(robot, dir / ("robot" + tag + ".log"));
  ASSERT_FALSE(rs.wait_line("robot-sim: endpoint ", 60.0).empty()) << rs.log();
  Proc fo(follower_a, dir / ("follower" + tag + ".log"));
  ASSERT_FALSE(fo.wait_line("follower: 1 kHz", 60.0).empty()) << fo.log() << rs.log();
  ASSERT_EQ(run_console(console_a, dir / ("console" + tag + ".log")), 0)
      << openmaster::app_test::slurp(dir / ("console" + tag + ".log"));
  machine.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  fo.signal(SIGTERM);
  ASSERT_EQ(fo.wait_exit(30.0), 0) << fo.log();
  rs.signal(SIGTERM);
  ASSERT_EQ(rs.wait_exit(30.0), 0) << rs.log();
  out.flog = fo.log();
  out.rlog = rs.log();
  std::printf("follower log tail:\n%s\nrobot-sim log tail:\n%s\n",
              out.flog.substr(out.flog.size() > 2500 ? out.flog.size() - 2500 : 0).c_str(),
              out.rlog.substr(out.rlog.size() > 800 ? out.rlog.size() - 800 : 0).c_str());
  // Holds while the console streamed: after the hands first engaged and before the last master
  // state arrived (the console's exit ends the stream: ~18 ms later both hands hold as
  // specified). A hold is explained when the machine stalled (the reference loops were late by
  // the hold's gap less 3 ms) or, for a stale feedback stream, when robot-sim's own loop (a test
  // peer on this machine) was that late; then the session runs once more.
  const openmaster::analysis::SessionData d =
      openmaster::analysis::read_session(dir / ("follower" + tag) / "session.mcap");
  int64_t last_rx = 0;
  for (const auto& h : d.hands) {
    if (!h.received.received_ns.empty()) last_rx = std::max(last_rx, h.received.received_ns.back());
  }
  double robot_late_ms = 0.0;
  if (const auto j = out.rlog.find("jitter max "); j != std::string::npos) {
    robot_late_ms = std::atof(out.rlog.c_str() + j + 11) * 1e-3;
  }
  int64_t first_engaged = 0;
  for (const Event& e : events(out.flog)) {
    if (e.state == "engaged" && first_engaged == 0) first_engaged = e.at_ns;
    if (e.state != "fault" || first_engaged == 0 || e.at_ns < first_engaged || e.at_ns > last_rx) {
      continue;
    }
    const double gap = std::max(e.since_valid_ms, e.cause_ms);
    const double late = machine_late_ms(machine, e.at_ns - static_cast<int64_t>((gap + 10.0) * 1e6),
                                        e.at_ns + 5'000'000);
    const bool stalled = late >= gap - 3.0;
    const bool robot_stalled = e.endpoint == "feedback_stale" && robot_late_ms >= e.cause_ms - 3.0;
    out.machine_explains = out.machine_explains && (stalled || robot_stalled);
    out.holds.push_back(e.hand + " " + e.reason + " endpoint=" + e.endpoint +
                        " since_valid=" + std::to_string(e.since_valid_ms) +
                        " ms cause=" + std::to_string(e.cause_ms) + " ms; machine late " +
                        std::to_string(late) + " ms, robot-sim's loop late up to " +
                        std::to_string(robot_late_ms) + " ms (" +
                        (stalled         ? "the machine stalled"
                         : robot_stalled ? "robot-sim stalled"
                                         : "neither the machine nor robot-sim stalled") +
                        ")");
  }
  const fs::path an = dir / ("analysis" + tag);
  const Result a = run(std::string(OPENMASTER_EXE) + " analyze '" +
                       (dir / ("follower" + tag) / "session.mcap").string() + "' --out '" +
                       an.string() + "' --quiet");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  out.analysis = load(an / "summary.json");
  (void)t;
}

void EndpointSession::bench_tracks_as_the_builtin_endpoint() {
  const std::string seed = "5";
  const std::string duration = "8";
  const fs::path inproc = dir_ / "inproc";
  const Result s = run(std::string(OPENMASTER_EXE) + " sim --scenario bench --duration " +
                       duration + " --seed " + seed + " --out '" + inproc.string() + "'");
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const nlohmann::json ref = load(inproc / "summary.json");

  const fs::path faults = dir_ / "faults.txt";
  std::ofstream(faults).close();
  BenchRun first;
  run_bench(*this, robot_args(faults), follower_args(dir_ / "follower0"),
            console_args("bench", duration, seed), dir_, "0", first);
  if (HasFatalFailure()) return;
  const BenchRun* used = &first;
  BenchRun second;
  if (!first.holds.empty()) {
    if (!first.machine_explains) {
      for (const auto& h : first.holds) ADD_FAILURE() << "hold while streaming: " << h;
      return;
    }
    for (const auto& h : first.holds) {
      std::printf("run 1: a machine stall held a hand (running once more): %s\n", h.c_str());
    }
    run_bench(*this, robot_args(faults), follower_args(dir_ / "follower1"),
              console_args("bench", duration, seed), dir_, "1", second);
    if (HasFatalFailure()) return;
    for (const auto& h : second.holds) ADD_FAILURE() << "run 2: hold while streaming: " << h;
    used = &second;
  }
  const nlohmann::json& got = used->analysis;
  // (Endpoint holds outside the stream — before the first engagement, after the console left —
  // are not failures; holds while streaming were checked in run_bench.)
  for (const char* side : {"right", "left"}) {
    const auto& r = ref[side];
    const auto& g = got[side];
    std::printf(
        "%s: delay %.1f ms (built-in in-process %.1f), raw %.3f mm (%.3f), aligned %.3f mm "
        "(%.3f), RCM p99 %.3f mm (%.3f)\n",
        side, g["delay_ms"].get<double>(), r["delay_ms"].get<double>(),
        g["tip_error_mm"]["raw_mean"].get<double>(), r["tip_error_mm"]["raw_mean"].get<double>(),
        g["tip_error_mm"]["aligned_mean"].get<double>(),
        r["tip_error_mm"]["aligned_mean"].get<double>(), g["rcm_deviation_mm"]["p99"].get<double>(),
        r["rcm_deviation_mm"]["p99"].get<double>());
    const double want = r["tip_error_mm"]["aligned_mean"].get<double>();
    EXPECT_NEAR(g["tip_error_mm"]["aligned_mean"].get<double>(), want, std::max(0.1, 0.2 * want))
        << side;
    EXPECT_EQ(g["timing"]["master_state"]["lost"], 0) << side;
    // The shaft stays on the trocar: the follower's own model of the reported joints
    // (ros2_joint), or the shaft line of the arm's measured_cp in its RCM frame (crtk).
    EXPECT_LT(g["rcm_deviation_mm"]["p99"].get<double>(), 0.5) << side;
  }
}

TEST_F(EndpointSession, BenchOverRos2JointTracksAsTheBuiltInEndpoint) {
  bench_tracks_as_the_builtin_endpoint();
}

TEST_F(EndpointSession, BenchOverCrtkTracksAsTheBuiltInEndpoint) {
  endpoint_ = "crtk";
  bench_tracks_as_the_builtin_endpoint();
}

// One injected fault on the right hand: robot-sim's line, then the follower's hold with its
// reason; then "resume" and a release + new engagement before the next.
struct EndpointSession::FaultCase {
  std::string line;      // robot-sim --faults line
  std::string endpoint;  // the follower's endpoint= reason
  bool timed = true;     // hold within 20 ms of the cause (cause_ms) and of the injection
  // > 0: a frozen arm, seen once the target has moved this far (m) past where it was at the
  // injection: the hold must come within 20 ms of that moment (or of the injection, if later),
  // found in the follower's recording of the target after the run.
  double moved_m = 0.0;
};

TEST_F(EndpointSession, InjectedFaultsHoldWithTheirReasonAndNeedReengagement) {
  // (Every malformed kind — missing name, NaN, wrong lengths — is checked at the reader in
  // tests/link/ros2_joint_test.cpp; here NaN stands for them end to end.)
  faults_hold_and_need_reengagement(
      {
          {"silence right", "feedback_stale", true},
          {"nan right", "feedback_malformed", true},
          // A frozen arm (joints reported bit-identical) is seen once the command has moved
          // frozen_command_rad past the frozen joints for the feedback window: how soon depends
          // on the operator's motion, so only the reason is checked (the delay is printed).
          {"freeze right", "feedback_frozen", false},
      },
      {"largest command-to-arm distance ", 0.05, "rad"});
}

TEST_F(EndpointSession, InjectedCrtkFaultsHoldWithTheirReasonAndNeedReengagement) {
  endpoint_ = "crtk";
  faults_hold_and_need_reengagement(
      {
          {"silence right", "feedback_stale", true},
          {"fault right", "robot_fault", true},
          {"invalid right", "feedback_malformed", true},
          // Seen once servo_cp has moved frozen_command_m (0.2 mm) past the frozen pose for
          // the feedback window: the delay after the injection depends on the operator's
          // motion, so it is timed from when the recorded target had moved that far.
          {"freeze right", "feedback_frozen", false, 0.0002},
      },
      // The largest step of the servo_cp tip robot-sim executed (from the measured tip for the
      // first after a hold).
      {"largest servo_cp step ", 0.002, "m"});
}

void EndpointSession::faults_hold_and_need_reengagement(const std::vector<FaultCase>& cases,
                                                        const CommandCheck& check) {
  const fs::path faults = dir_ / "faults.txt";
  std::ofstream(faults).close();
  MachineStallWatch machine(kFollowerRt + 1);
  Proc rs(robot_args(faults), dir_ / "robot.log");
  ASSERT_FALSE(rs.wait_line("robot-sim: endpoint " + endpoint_, 60.0).empty()) << rs.log();
  Proc fo(follower_args(dir_ / "follower"), dir_ / "follower.log");
  ASSERT_FALSE(fo.wait_line("follower: 1 kHz", 60.0).empty()) << fo.log() << rs.log();
  // The console runs its whole session (long enough for every case) on a thread of the test.
  std::thread console(
      [this] { (void)run_console(console_args("clutch", "30", "3"), dir_ / "console.log"); });
  struct Join {
    std::thread& t;
    ~Join() {
      if (t.joinable()) t.join();
    }
  } join_console{console};
  auto append = [&](const std::string& line) {
    std::ofstream(faults, std::ios::app) << line << "\n";
  };
  auto engaged_after = [&](std::size_t from) {
    const auto ev = events(fo.log());
    for (std::size_t i = from; i < ev.size(); ++i) {
      if (ev[i].hand == "right" && ev[i].state == "engaged") return i + 1;
    }
    return std::size_t{0};
  };
  auto wait_engaged = [&](std::size_t from) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < deadline) {
      if (const std::size_t at = engaged_after(from); at > 0) return at;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return std::size_t{0};
  };
  std::size_t cursor = wait_engaged(0);
  ASSERT_GT(cursor, 0u) << "right never engaged\n" << fo.log();
  std::vector<std::string> late;  // holds later than 20 ms, with the machine's view
  std::vector<MotionTimedHold> motion_timed;
  for (const FaultCase& c : cases) {
    // Let it follow for a moment, then inject.
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const std::size_t rs_from = rs.log().size();
    append(c.line);
    const std::string inj = rs.wait_line("inject " + c.line.substr(0, c.line.find(' ')), 5.0);
    ASSERT_FALSE(inj.empty()) << rs.log();
    (void)rs_from;
    const int64_t inject_ns = std::atoll(inj.substr(inj.find("at_ns=") + 6).c_str());
    // The hold.
    Event hold;
    bool held = false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    std::size_t reengage_from = cursor;
    while (!held && std::chrono::steady_clock::now() < deadline) {
      const auto ev = events(fo.log());
      for (std::size_t i = cursor; i < ev.size(); ++i) {
        // The endpoint's hold (a stale master stream on a loaded machine may come first).
        if (ev[i].hand == "right" && ev[i].state == "fault" && ev[i].at_ns >= inject_ns &&
            ev[i].reason == "follower_fault" && ev[i].endpoint != "none") {
          hold = ev[i];
          held = true;
          reengage_from = i + 1;
          break;
        }
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_TRUE(held) << c.line << ": no hold\n" << fo.log();
    EXPECT_EQ(hold.reason, "follower_fault") << c.line;
    EXPECT_EQ(hold.endpoint, c.endpoint) << c.line;
    const double after_inject_ms = static_cast<double>(hold.at_ns - inject_ns) * 1e-6;
    std::printf("%s: held with endpoint=%s %.2f ms after the injection, %.2f ms after its cause\n",
                c.line.c_str(), hold.endpoint.c_str(), after_inject_ms, hold.cause_ms);
    if (c.timed && (after_inject_ms > 20.0 || hold.cause_ms > 20.0)) {
      const double m = machine_late_ms(machine, inject_ns - 5'000'000, hold.at_ns + 5'000'000);
      late.push_back(c.line + ": " + std::to_string(after_inject_ms) + " ms after injection, " +
                     std::to_string(hold.cause_ms) + " ms after cause; machine late " +
                     std::to_string(m) + " ms" +
                     (m >= after_inject_ms - 20.0 ? " (the machine stalled)" : ""));
      if (m < after_inject_ms - 20.0) ADD_FAILURE() << late.back();
    }
    if (c.moved_m > 0.0) motion_timed.push_back({c.line, c.moved_m, inject_ns, hold.at_ns});
    append("resume right");
    // Re-engagement: the hand follows again only after a release and a new engagement.
    const std::size_t again = wait_engaged(reengage_from);
    ASSERT_GT(again, 0u) << c.line << ": never re-engaged\n" << fo.log();
    const auto ev = events(fo.log());
    bool released = false;
    for (std::size_t i = reengage_from; i + 1 < again; ++i) {
      if (ev[i].hand == "right" && ev[i].state == "released") released = true;
    }
    EXPECT_TRUE(released) << c.line << ": engaged again without a release\n" << fo.log();
    cursor = again;
  }
  for (const auto& l : late) std::printf("late hold: %s\n", l.c_str());
  machine.stop();
  fo.signal(SIGTERM);
  const int fcode = fo.wait_exit(30.0);
  rs.signal(SIGTERM);
  const int rcode = rs.wait_exit(30.0);
  console.join();  // the session ends by itself (30 s)
  ASSERT_EQ(fcode, 0) << fo.log();
  ASSERT_EQ(rcode, 0) << rs.log();
  const std::string flog = fo.log();
  const std::string rlog = rs.log();
  std::printf("follower log tail:\n%s\nrobot-sim log tail:\n%s\n",
              flog.substr(flog.size() > 2500 ? flog.size() - 2500 : 0).c_str(),
              rlog.substr(rlog.size() > 800 ? rlog.size() - 800 : 0).c_str());
  // No command made from unvalidated feedback: while held the follower sent nothing, and no
  // command robot-sim executed was far from where its arm was (a target computed from stale or
  // bad joints would be).
  const auto at = rlog.find("  right: ");
  ASSERT_NE(at, std::string::npos) << rlog;
  const auto st = rlog.find(check.key, at);
  ASSERT_NE(st, std::string::npos) << rlog;
  const double step = std::atof(rlog.c_str() + st + check.key.size());
  std::printf("right: %s%.6f %s\n", check.key.c_str(), step, check.unit.c_str());
  EXPECT_LT(step, check.bound) << rlog;
  EXPECT_NE(flog.find("withheld while held"), std::string::npos) << flog;
  check_motion_timed_holds(dir_ / "follower" / "session.mcap", motion_timed, machine);
}

}  // namespace
