// Two processes over DDS on loopback: `openmaster console --transport dds` (simulated console,
// real time) and `openmaster follower` (adapters + RCM on the simulated dual FR3, real time),
// each test on its own DDS domain and topic namespace, both processes at SCHED_FIFO (the
// follower's 1 kHz loop above the console's 200 Hz one).
//   1. The bench scenario over DDS tracks as the in-process `openmaster sim` does for the same
//      seed (tolerances below, with the reason for each).
//   2. Process faults: the console is SIGKILLed mid-session → both follower hands hold within
//      the stale window (from the follower's event log); a restarted console (sequence from 0)
//      is adopted and re-engaged cleanly (released first, no target jump); the follower is then
//      SIGKILLed mid-session → the console runs its whole session and ends cleanly, and the
//      follower's recording up to the kill is readable.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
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
#include "link/messages.hpp"

namespace {

namespace fs = std::filesystem;
using openmaster::app_test::load;
using openmaster::app_test::Proc;
using openmaster::app_test::Result;
using openmaster::app_test::run;

// One follower event line: "event t_s=… hand=… state=… reason=… since_rx_ms=… jump_mm=… …".
struct Event {
  double t_s = 0;
  std::string hand, state, reason;
  double since_rx_ms = 0, since_valid_ms = 0, tick_gap_ms = 0, late_ms = 0, jump_mm = 0;
  int resyncs = 0;
};

std::vector<Event> events(const std::string& log, std::size_t from = 0) {
  std::vector<Event> out;
  std::istringstream in(log.substr(std::min(from, log.size())));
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
    e.t_s = std::atof(kv["t_s"].c_str());
    e.hand = kv["hand"];
    e.state = kv["state"];
    e.reason = kv["reason"];
    e.since_rx_ms = std::atof(kv["since_rx_ms"].c_str());
    e.since_valid_ms = std::atof(kv["since_valid_ms"].c_str());
    e.tick_gap_ms = std::atof(kv["tick_gap_ms"].c_str());
    e.late_ms = std::atof(kv["late_ms"].c_str());
    e.jump_mm = std::atof(kv["jump_mm"].c_str());
    e.resyncs = std::atoi(kv["resyncs"].c_str());
    out.push_back(e);
  }
  return out;
}

// SCHED_FIFO priorities of the processes' loops and DDS threads (dds_args), rate-monotonic as on
// one real-time host: the follower's 1 kHz loop above the console's 200 Hz loop, so that after a
// stall of the machine the follower does not wait behind the console's catch-up cycles (its
// lockstep scheduler runs the missed ones back to back, at its own priority).
constexpr int kConsoleRt = 10;
constexpr int kFollowerRt = 20;

// A hold of one hand while the console was still streaming (from the follower's recording).
struct Hold {
  std::string text;              // what, when, the loop's gap, the machine beside it
  bool machine_stalled = false;  // the reference loops were late by >= the gap - 3 ms
};

struct DdsBenchRun {
  std::vector<Hold> holds;
  int64_t major_faults = 0;  // the follower's loop thread over the session
  nlohmann::json analysis;   // `openmaster analyze` of the follower's recording
};

class DdsSession : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ =
        fs::temp_directory_path() / ("openmaster_ddstest_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A domain and namespace of this run alone (parallel ctest runs must not see each other).
    domain_ = std::to_string(100 + (getpid() + static_cast<int>(name.size())) % 120);
    ns_ = "ddstest_" + std::to_string(getpid()) + "_" + std::to_string(name.size());
  }
  // Both processes run their loops and CycloneDDS's threads at SCHED_FIFO: on a loaded test
  // machine a time-shared 200 Hz or 1 kHz loop is preempted for tens of ms, which the follower
  // rightly reads as a stale stream. Where the priority is refused the processes say so and run
  // time-shared (BenchOverDdsTracksAsInProcess then fails: it checks the follower's loop got it).
  [[nodiscard]] std::vector<std::string> dds_args(int rt_priority) const {
    return {"--domain", domain_, "--namespace", ns_, "--rt-priority", std::to_string(rt_priority)};
  }
  [[nodiscard]] std::vector<std::string> console_args(const std::string& duration,
                                                      const std::string& seed) const {
    std::vector<std::string> a{
        "console", "--devices", "sim",         "--scenario", "bench",      "--duration", duration,
        "--seed",  seed,        "--transport", "dds",        "--realtime", "--dds-wait", "60"};
    for (const auto& x : dds_args(kConsoleRt)) a.push_back(x);
    return a;
  }
  [[nodiscard]] std::vector<std::string> follower_args(const fs::path& out) const {
    // Runs until the test signals it (--duration 0): no session length to race on a slow run.
    std::vector<std::string> a{"follower", "--out", out.string(), "--duration", "0"};
    for (const auto& x : dds_args(kFollowerRt)) a.push_back(x);
    return a;
  }
  // One follower + console bench session over DDS (files under dir_/follower<attempt>), with
  // the machine's reference loops beside it; fatal failures for a process that does not start,
  // exit cleanly or analyse.
  void run_bench(int attempt, const std::string& duration, const std::string& seed,
                 DdsBenchRun& out) const;
  fs::path dir_;
  std::string domain_, ns_;
};

void DdsSession::run_bench(int attempt, const std::string& duration, const std::string& seed,
                           DdsBenchRun& out) const {
  // The follower's 1 kHz loop runs at SCHED_FIFO 20 and is checked to be granted it; its
  // thread's kernel counters over the session (run-queue wait, switches, page faults) are
  // printed, so a stall shows where it came from: the loop computing, blocked in the process,
  // or not run. The machine's own stalls beside it: bare loops one priority above the processes.
  openmaster::app_test::MachineStallWatch machine(kFollowerRt + 1);
  const std::string tag = std::to_string(attempt);
  const fs::path fdir = dir_ / ("follower" + tag);
  Proc follower(follower_args(fdir), dir_ / ("follower" + tag + ".log"));
  ASSERT_FALSE(follower.wait_line("follower: 1 kHz", 60.0).empty()) << follower.log();
  const openmaster::app_test::ThreadSched before =
      openmaster::app_test::thread_sched(follower.pid(), follower.pid());
  Proc console(console_args(duration, seed), dir_ / ("console" + tag + ".log"));
  ASSERT_EQ(console.wait_exit(120.0), 0) << console.log();
  const openmaster::app_test::ThreadSched after =
      openmaster::app_test::thread_sched(follower.pid(), follower.pid());
  machine.stop();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  follower.signal(SIGTERM);
  ASSERT_EQ(follower.wait_exit(30.0), 0) << follower.log();
  const std::string clog = console.log();
  const std::string flog = follower.log();
  const std::string loop_sched = openmaster::app_test::sched_delta(before, after);
  out.major_faults = after.majflt - before.majflt;
  std::printf("run %d: follower 1 kHz loop thread over the session: %s\n", attempt + 1,
              loop_sched.c_str());
  {
    const auto late = machine.late();
    double worst_ms = 0.0;
    for (const auto& l : late) worst_ms = std::max(worst_ms, static_cast<double>(l.late_ns) * 1e-6);
    std::printf(
        "run %d: machine: %zu wake-ups later than 2 ms of %d bare 1 kHz reference loops (%d at "
        "SCHED_FIFO %d), worst %.2f ms\n",
        attempt + 1, late.size(), machine.loops(), machine.realtime_loops(), kFollowerRt + 1,
        worst_ms);
  }
  ASSERT_TRUE(before.ok && after.ok) << "cannot read /proc/" << follower.pid() << "/task";
  // The loop runs where the test says it does (dds_args): otherwise a loaded machine preempts it
  // and a hold measures the machine.
  EXPECT_EQ(after.policy, 1) << "SCHED_FIFO refused?\n" << flog;
  EXPECT_EQ(after.rt_priority, kFollowerRt) << flog;
  EXPECT_NE(clog.find("dds    write failures 0"), std::string::npos) << clog;
  std::string flog_events;
  for (const auto& e : events(flog)) {
    flog_events += e.hand + " " + e.state + " " + e.reason + " t=" + std::to_string(e.t_s) +
                   " s, since_rx " + std::to_string(e.since_rx_ms) + " ms, tick_gap " +
                   std::to_string(e.tick_gap_ms) + " ms, late " + std::to_string(e.late_ms) +
                   " ms\n";
  }
  const fs::path an = dir_ / ("analysis" + tag);
  const Result a = run(std::string(OPENMASTER_EXE) + " analyze '" +
                       (fdir / "session.mcap").string() + "' --out '" + an.string() + "' --quiet");
  ASSERT_EQ(a.exit_code, 0) << a.output;
  out.analysis = load(an / "summary.json");
  std::printf("run %d: follower log tail:\n%s\n", attempt + 1,
              flog.substr(flog.size() > 1500 ? flog.size() - 1500 : 0).c_str());

  // No hold while the console streamed, from the follower's own recording: after each hand
  // first engaged, its adapter reads engaged or released (the scenario's clutch) until the
  // stream ends; the first fault comes after the last master state was received (the console
  // exited: the stale window then holds the hand, as specified).
  const openmaster::analysis::SessionData d =
      openmaster::analysis::read_session(fdir / "session.mcap");
  ASSERT_EQ(d.hands.size(), 2u);
  for (const auto& h : d.hands) {
    const auto& st = h.follower.adapter_state;
    const auto& t = h.follower.tip_F.t_ns;
    ASSERT_FALSE(h.received.received_ns.empty()) << h.side;
    const int64_t last_rx = h.received.received_ns.back();
    std::size_t i = 0;
    while (i < st.size() && st[i] != static_cast<uint8_t>(openmaster::link::AdapterState::kEngaged))
      ++i;
    ASSERT_LT(i, st.size()) << h.side << " never engaged\n" << flog_events;
    while (i < st.size() && st[i] != static_cast<uint8_t>(openmaster::link::AdapterState::kFault))
      ++i;
    if (i >= st.size() || t[i] > last_rx) continue;
    // Where the time went: the loop's own gap before the hold (its recorded cycles), and the
    // machine's reference loops over that gap.
    std::size_t g = i;
    for (std::size_t k = i > 50 ? i - 50 : 1; k <= i; ++k) {
      if (t[k] - t[k - 1] > t[g] - t[g - 1]) g = k;
    }
    // The loop wakes after its slot time: the window runs on to 30 ms past the hold's slot.
    const int64_t from = t[g - 1], to = t[i] + 30'000'000;
    const auto w = machine.worst_in(from, to);
    const double gap_ms = static_cast<double>(t[g] - t[g - 1]) * 1e-6;
    std::string nearby;
    for (const auto& l : machine.late()) {
      if (l.deadline_ns >= from - 30'000'000 && l.deadline_ns <= to) {
        nearby += " cpu" + std::to_string(l.cpu) + "@" +
                  std::to_string(static_cast<double>(l.deadline_ns - t.front()) * 1e-9) +
                  "s:" + std::to_string(static_cast<double>(l.late_ns) * 1e-6) + "ms";
      }
    }
    Hold hold;
    // The machine stalled when a reference loop, which does nothing but sleep to 1 ms deadlines
    // one priority above the follower, was itself late by the follower's gap less 3 ms (the
    // follower records every 2nd cycle, and wakes up to 1 ms after its slot).
    hold.machine_stalled = static_cast<double>(w.late_ns) * 1e-6 >= gap_ms - 3.0;
    std::ostringstream o;
    o << h.side << " held at t=" << static_cast<double>(t[i] - t.front()) * 1e-9
      << " s while the console was still streaming (its last sample "
      << static_cast<double>(last_rx - t[i]) * 1e-6
      << " ms later). The follower's cycles before it: " << gap_ms
      << " ms between two recorded cycles (2 ms when on time); the machine's reference loops "
         "over that gap: worst lateness "
      << static_cast<double>(w.late_ns) * 1e-6 << " ms (cpu " << w.cpu << ") — "
      << (hold.machine_stalled ? "the machine stalled, not the follower"
                               : "the machine did not stall: the follower did")
      << "; all late reference wake-ups near it:" << nearby
      << ". Follower loop thread over the session: " << loop_sched << "\nevents:\n"
      << flog_events;
    hold.text = o.str();
    out.holds.push_back(std::move(hold));
  }
}

TEST_F(DdsSession, BenchOverDdsTracksAsInProcess) {
  const std::string seed = "5";
  const std::string duration = "12";
  // In process, as fast as possible.
  const fs::path inproc = dir_ / "inproc";
  const Result s = run(std::string(OPENMASTER_EXE) + " sim --scenario bench --duration " +
                       duration + " --seed " + seed + " --out '" + inproc.string() + "'");
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const nlohmann::json ref = load(inproc / "summary.json");

  // Over DDS, two processes in real time. A stale hold while the console streams is a failure,
  // with one exception that is proven, not assumed (issue 19): the machine itself stalled — the
  // bare reference loops beside the session, one priority above it on every CPU, were late by as
  // much as the follower's gap before the hold (so nothing in the follower's process caused it),
  // and the follower's loop thread took no major page fault (its memory is locked). Then the
  // session runs once more and that run must have no hold at all.
  DdsBenchRun first;
  run_bench(0, duration, seed, first);
  if (HasFatalFailure()) return;
  const DdsBenchRun* used = &first;
  DdsBenchRun second;
  if (!first.holds.empty()) {
    bool machine = true;
    for (const Hold& h : first.holds) machine = machine && h.machine_stalled;
    machine = machine && first.major_faults == 0;
    if (!machine) {
      for (const Hold& h : first.holds) ADD_FAILURE() << h.text;
      return;
    }
    for (const Hold& h : first.holds) {
      std::printf("run 1: a machine stall held a hand (running the session once more):\n%s\n",
                  h.text.c_str());
    }
    run_bench(1, duration, seed, second);
    if (HasFatalFailure()) return;
    for (const Hold& h : second.holds) ADD_FAILURE() << "run 2 (after a machine stall): " << h.text;
    used = &second;
  }
  const nlohmann::json& got = used->analysis;

  for (const char* side : {"right", "left"}) {
    const auto& r = ref[side];
    const auto& g = got[side];
    std::printf(
        "%s: delay %.1f ms (in-process %.1f), raw %.3f mm (%.3f), aligned %.3f mm (%.3f), "
        "RCM p99 %.3f mm (%.3f)\n",
        side, g["delay_ms"].get<double>(), r["delay_ms"].get<double>(),
        g["tip_error_mm"]["raw_mean"].get<double>(), r["tip_error_mm"]["raw_mean"].get<double>(),
        g["tip_error_mm"]["aligned_mean"].get<double>(),
        r["tip_error_mm"]["aligned_mean"].get<double>(), g["rcm_deviation_mm"]["p99"].get<double>(),
        r["rcm_deviation_mm"]["p99"].get<double>());
    // Delay: the DDS path adds its one-way latency (~0.1–1 ms against the in-process 0.2 ms)
    // and up to one 1-kHz tick before the sample is applied; ±5 ms also covers the fit's
    // resolution on a 12 s run.
    EXPECT_NEAR(g["delay_ms"].get<double>(), r["delay_ms"].get<double>(), 5.0) << side;
    // Tracking error: the same motion through the same controllers; the real-time follower
    // applies each sample at a jittered wall-clock tick instead of a lockstep one, so the
    // figures agree within 0.1 mm (absolute) or 20 %, whichever is larger.
    for (const char* k : {"raw_mean", "aligned_mean"}) {
      const double want = r["tip_error_mm"][k].get<double>();
      EXPECT_NEAR(g["tip_error_mm"][k].get<double>(), want, std::max(0.1, 0.2 * want))
          << side << " " << k;
    }
    // RCM: a property of the follower controller, not the link.
    EXPECT_LT(g["rcm_deviation_mm"]["p99"].get<double>(), 0.5) << side;
    EXPECT_EQ(g["timing"]["master_state"]["lost"], 0) << side;
  }
}

TEST_F(DdsSession, ProcessKillsHoldAndRestartsReengageCleanly) {
  const fs::path fdir = dir_ / "follower";
  Proc follower(follower_args(fdir), dir_ / "follower.log");

  // Session 1: both hands engage, then the console dies without a word.
  {
    Proc console(console_args("40", "6"), dir_ / "console1.log");
    ASSERT_TRUE(follower.wait_for({"hand=right state=engaged", "hand=left state=engaged"}, 90.0))
        << follower.log() << console.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    const std::size_t kill_mark = follower.log().size();
    console.signal(SIGKILL);
    EXPECT_EQ(console.wait_exit(10.0), -1);
    EXPECT_TRUE(follower.wait_for(
        {"hand=right state=fault reason=stale_stream", "hand=left state=fault reason=stale_stream"},
        20.0, kill_mark))
        << follower.log().substr(kill_mark);
  }
  const std::string after_kill = follower.log();
  const std::size_t mark = after_kill.size();
  for (const char* hand : {"right", "left"}) {
    const std::vector<Event> ev = events(after_kill);
    const Event* hold = nullptr;
    for (const auto& e : ev) {
      if (e.hand == hand && e.state == "fault") hold = &e;
    }
    ASSERT_NE(hold, nullptr) << hand << "\n" << after_kill;
    EXPECT_EQ(hold->reason, "stale_stream") << hand;
    // Stale window 18 ms, run on the loop's ticks from the one that applied the last sample:
    // the hold comes at the first tick past it (strictly > 18 ms; the tick before was not).
    // That is a property of the software and holds however late the machine wakes the loop.
    EXPECT_GT(hold->since_valid_ms, 18.0) << hand << "\n" << after_kill;
    EXPECT_LE(hold->since_valid_ms - hold->tick_gap_ms, 18.0 + 0.005) << hand << "\n" << after_kill;
    // In wall-clock time from the sample's arrival: up to one tick before it was applied, the
    // window, and the tick that detects it: <= 20 ms with the loop on time. A shared machine
    // (sanitizers, the other test, the two processes on two cores) wakes the loop late at
    // times; that lateness, measured by the follower itself, adds to the bound and no more.
    EXPECT_LE(hold->since_rx_ms, 20.0 + hold->late_ms) << hand << "\n" << after_kill;
    std::printf(
        "%s: held %.2f ms after the last sample from the killed console arrived (%.2f ms after "
        "the tick that applied it; loop lateness %.2f ms)\n",
        hand, hold->since_rx_ms, hold->since_valid_ms, hold->late_ms);
  }

  // Session 2: the console restarts (its sequence starts from 0 again).
  {
    Proc console(console_args("6", "6"), dir_ / "console2.log");
    ASSERT_EQ(console.wait_exit(90.0), 0) << console.log();
  }
  const std::string after_restart = follower.log();
  for (const char* hand : {"right", "left"}) {
    const std::vector<Event> ev = events(after_restart, mark);
    bool released = false, engaged = false;
    for (const auto& e : ev) {
      if (e.hand != hand) continue;
      if (!engaged && e.state == "released") released = true;
      if (e.state == "engaged" && !engaged) {
        engaged = true;
        EXPECT_TRUE(released) << hand << ": engaged without a release first";
        EXPECT_EQ(e.resyncs, 1) << hand << ": the restarted stream was adopted once";
        // The new engagement anchors at the held tip: the target does not jump.
        EXPECT_LT(e.jump_mm, 0.05) << hand;
        std::printf("%s: re-engaged at t=%.3f s, target jump %.4f mm\n", hand, e.t_s, e.jump_mm);
      }
    }
    EXPECT_TRUE(engaged) << hand << "\n" << after_restart.substr(mark);
  }

  // Session 3: the follower dies mid-session; the console runs its whole session regardless
  // (its 200 Hz cycle never waits for the follower) and ends cleanly; the recording up to the
  // kill is readable.
  double engaged3_s = -1.0;  // the right adapter's engagement in session 3, follower time
  {
    Proc console(console_args("8", "7"), dir_ / "console3.log");
    const std::size_t mark3 = follower.log().size();
    ASSERT_TRUE(
        follower.wait_for({"hand=right state=engaged", "hand=left state=engaged"}, 60.0, mark3))
        << follower.log().substr(mark3) << console.log();
    for (const auto& e : events(follower.log(), mark3)) {
      if (e.hand == "right" && e.state == "engaged" && engaged3_s < 0) engaged3_s = e.t_s;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    follower.signal(SIGKILL);
    EXPECT_EQ(follower.wait_exit(10.0), -1);
    ASSERT_EQ(console.wait_exit(60.0), 0) << console.log();
    const std::string clog = console.log();
    // The whole 8 s of the console's session ran (simulated time: the console's own count).
    EXPECT_NE(clog.find("console: 8.0 s simulated"), std::string::npos) << clog;
    EXPECT_NE(clog.find("last state"), std::string::npos) << clog;
  }
  ASSERT_GT(engaged3_s, 0.0);
  const Result ins =
      run(std::string(OPENMASTER_EXE) + " inspect '" + (fdir / "session.mcap").string() + "'");
  // Truncated (no summary, no footer), but every flushed chunk reads back.
  EXPECT_NE(ins.output.find("bad chunks 0"), std::string::npos) << ins.output;
  // What is readable reaches past session 3's engagement, counted on the recording's own clock
  // rather than on how long the run took: the kill came at least 1 s after that engagement was
  // logged and the recorder flushes every 250 ms, so the file must hold the right adapter engaged
  // at the engagement's time (the recording's time from its first follower_state, which is the
  // follower's first cycle; event times count from the same start) and at least 0.2 s of
  // records after it (0.75 s by the flush period: a margin of 0.55 s; measured 0.76–1.05 s in 40
  // runs beside two busy loops).
  const openmaster::analysis::SessionData d =
      openmaster::analysis::read_session(fdir / "session.mcap");
  ASSERT_EQ(d.hands.size(), 2u);
  const auto& fol = d.hands[0].follower;
  ASSERT_GT(fol.tip_F.t_ns.size(), 2u);
  const int64_t t0 = fol.tip_F.t_ns.front();
  const double readable_s = static_cast<double>(fol.tip_F.t_ns.back() - t0) * 1e-9;
  EXPECT_GT(readable_s, engaged3_s + 0.2) << "the readable recording ends too early";
  std::size_t at = 0;
  const auto engaged_ns = t0 + static_cast<int64_t>((engaged3_s + 0.01) * 1e9);
  while (at + 1 < fol.tip_F.t_ns.size() && fol.tip_F.t_ns[at] < engaged_ns) ++at;
  EXPECT_EQ(fol.adapter_state[at], static_cast<uint8_t>(openmaster::link::AdapterState::kEngaged))
      << "at t=" << engaged3_s + 0.01 << " s";
  std::printf(
      "killed follower's recording: %zu right follower_state messages readable, up to t=%.3f s; "
      "session 3 engaged at t=%.3f s\n",
      fol.tip_F.t_ns.size(), readable_s, engaged3_s);
}

}  // namespace

namespace {

TEST(LinkBench, InjectedFaultsReachTheRealReceptionPathAndMalformedSamplesAreDroppedWithAReason) {
  const fs::path json = fs::temp_directory_path() /
                        ("openmaster_linkbench_inject_" + std::to_string(getpid()) + ".json");
  const Result r =
      run(std::string(OPENMASTER_EXE) + " link-bench --rate 200 --duration 4 " +
          "--no-ddsperf --domain " + std::to_string(100 + getpid() % 100) +
          " --inject corrupt=0.1,dup=0.02,loss=0.01,seed=2 --json '" + json.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = load(json);
  fs::remove(json);
  EXPECT_EQ(j["sent"], 801);
  EXPECT_EQ(j["write_failures"], 0);
  EXPECT_GT(j["inject"]["corrupted"].get<int>(), 10) << j.dump(2);
  EXPECT_GT(j["inject"]["lost"].get<int>(), 0) << j.dump(2);
  EXPECT_GT(j["inject"]["duplicated"].get<int>(), 0) << j.dump(2);
  // Bit flips that break the codec's rules reach the subscriber and are dropped there with a
  // reason; the event-driven adapter then holds (a decode-error fault).
  EXPECT_GT(j["malformed"].get<int>(), 0) << j.dump(2);
  int by_reason = 0;
  for (const auto& [reason, count] : j["malformed_by_reason"].items())
    by_reason += count.get<int>();
  EXPECT_EQ(by_reason, j["malformed"].get<int>()) << j.dump(2);
  EXPECT_GT(j["target_update"]["event_faults"].get<int>(), 0) << j.dump(2);
  // Whatever was not lost, corrupted beyond sending, or dropped as malformed was delivered.
  EXPECT_LT(j["delivered"].get<int>(), 801);
  EXPECT_GT(j["delivered"].get<int>(), 650);
}

}  // namespace
