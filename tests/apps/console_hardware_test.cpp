// `openmaster console --devices hardware` end to end (issue 20): `openmaster emulate --rig` runs
// the console's devices as a process of its own — PiPERs and MF4005 axes behind emulated SLCAN
// adapters on ptys, the grasp sensors' CSV on ptys, the pedals' input events on FIFOs — with the
// MuJoCo leader rig and the simulated operator behind them (bench script, seed 5); the console
// runs unchanged on it as on the hardware, on the wall clock, publishing over DDS to the bare
// IDL-only subscriber (tests/interop). Measured: 60 s at 200 Hz, no missed slot, no lost or
// malformed frame, every sample with fresh arm, wrist and grasp data after the start, and the
// console's tool point against the rig's true one (the emulator's truth file, interpolated at
// each master state's stamp) within 0.1 mm RMS of the same figure in `--devices emulated` mode.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "analysis/session_reader.hpp"
#include "app_test_support.hpp"

namespace {

namespace fs = std::filesystem;
namespace at = openmaster::app_test;

constexpr int kEmulateRt = 30;  // the devices: above the console, as hardware is not preempted
constexpr int kConsoleRt = 20;

struct TruthSample {
  int64_t t_ns;
  std::array<Eigen::Vector3d, 2> p;
};

[[maybe_unused]] std::vector<TruthSample> read_truth(const fs::path& path) {
  std::vector<TruthSample> out;
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream ls(line);
    TruthSample s{};
    long long t = 0;
    ls >> t >> s.p[0].x() >> s.p[0].y() >> s.p[0].z() >> s.p[1].x() >> s.p[1].y() >> s.p[1].z();
    if (!ls) continue;
    s.t_ns = t;
    out.push_back(s);
  }
  return out;
}

// RMS of |p_W − truth(t)| over one hand's valid master states inside the truth's time span, m.
[[maybe_unused]] double tracking_rms(const openmaster::analysis::MasterSeries& m,
                                     const std::vector<TruthSample>& tr, std::size_t hand, int& n) {
  double sum = 0.0;
  n = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < m.size(); ++i) {
    // Only valid samples carry a tool point (the first cycles, before the arm's first complete
    // feedback, are flagged invalid with whatever the estimate held: 0.58 m off was seen).
    if ((m.flags[i] & 1U) == 0) continue;
    const int64_t t = m.t_ns[i];
    while (k + 1 < tr.size() && tr[k + 1].t_ns <= t) ++k;
    if (k + 1 >= tr.size() || tr[k].t_ns > t) continue;
    const double a = static_cast<double>(t - tr[k].t_ns) /
                     static_cast<double>(std::max<int64_t>(1, tr[k + 1].t_ns - tr[k].t_ns));
    const Eigen::Vector3d truth = (1.0 - a) * tr[k].p[hand] + a * tr[k + 1].p[hand];
    sum += (m.p_W_m[i] - truth).squaredNorm();
    ++n;
  }
  return n > 0 ? std::sqrt(sum / n) : -1.0;
}

// "est RMS mm" of each hand from `console`'s figures table.
[[maybe_unused]] std::array<double, 2> printed_est_rms_mm(const std::string& log) {
  std::array<double, 2> out{-1.0, -1.0};
  std::istringstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    for (std::size_t h = 0; h < 2; ++h) {
      const std::string side = h == 0 ? "right " : "left  ";
      if (line.rfind(side, 0) != 0 || line.find('%') == std::string::npos) continue;
      std::istringstream ls(line);
      std::vector<std::string> tok;
      std::string t;
      while (ls >> t) tok.push_back(t);
      if (tok.size() >= 11) out[h] = std::atof(tok[9].c_str());
    }
  }
  return out;
}

class ConsoleHardware : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("openmaster_hw_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    domain_ = std::to_string(100 + (getpid() + 31 + static_cast<int>(name.size())) % 120);
    ns_ = "hwtest_" + std::to_string(getpid());
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string domain_, ns_;
};

// The 60 s run (issue 20's first "Done when"). On this VM the machine stalls for 10–25 ms several
// times a minute (the bare reference loops see it); such a stall tripped the PiPER's 25 ms
// feedback watchdog until the drivers counted the host's running time (host_absence.hpp); since,
// a 20.7 ms stall was ridden through with 1 sample per hand without its wrist flag, 0.019–0.039 mm
// RMS against the truth.
// What one 60 s session on the emulate process measured.
struct Session {
  std::array<double, 2> rms_mm{-1.0, -1.0};  // tool point against the rig's truth
  std::array<int, 2> not_ok{-1, -1};         // samples after 1 s without every flag
  bool missed_slots = false;                 // the console's loop missed a 5 ms slot
  double stall_ms = 0.0;                     // the machine's worst stall beside it
  int stall_samples = 0;  // samples the machine's stalls explain (per stall: its 5 ms slots + 2)
};

// One 60 s session (files under `dir`): the console's figures and the bare subscriber checked,
// the tracking per hand into `out`.
void sixty_second_session(const fs::path& dir, const std::string& domain_, const std::string& ns_,
                          Session& out) {
  const fs::path dir_ = dir;
  fs::create_directories(dir_);
  const std::string seed = "5";
  const fs::path dev = dir_ / "devices";
  at::Proc emu(
      {"emulate", "--rig", "--scenario", "bench", "--seed", seed, "--dir", dev.string(), "--truth",
       (dir_ / "truth.csv").string(), "--rt-priority", std::to_string(kEmulateRt)},
      dir_ / "emulate.log");
  ASSERT_FALSE(emu.wait_line("emulate: ready", 60.0).empty()) << emu.log();

  // The bare subscriber: both hands' MasterState and the left PoseStamped, every field checked.
  at::Result sub;
  std::thread subscriber([&] {
    sub = at::run("ROS_DOMAIN_ID=" + domain_ + " " + OPENMASTER_IDL_SUBSCRIBER + " " + ns_ +
                  " 11000 150 console-wallclock");
  });
  at::MachineStallWatch machine(kConsoleRt + 1);
  at::Proc console({"console",
                    "--devices",
                    "hardware",
                    "--config",
                    (dev / "devices.yaml").string(),
                    "--right",
                    (dev / "leader_right.yaml").string(),
                    "--left",
                    (dev / "leader_left.yaml").string(),
                    "--duration",
                    "60",
                    "--out",
                    (dir_ / "hw").string(),
                    "--transport",
                    "dds",
                    "--dds-wait",
                    "60",
                    "--domain",
                    domain_,
                    "--namespace",
                    ns_,
                    "--rt-priority",
                    std::to_string(kConsoleRt)},
                   dir_ / "console.log");
  const int code = console.wait_exit(150.0);
  machine.stop();
  subscriber.join();
  emu.signal(SIGTERM);
  EXPECT_EQ(emu.wait_exit(20.0), 0) << emu.log();
  const std::string clog = console.log();
  std::printf("%s\n", clog.substr(clog.find("console: stopped")).c_str());
  ASSERT_EQ(code, 0) << clog;
  EXPECT_NE(clog.find("console: stopped: end"), std::string::npos) << clog;
  // 200 Hz on the wall clock: no missed slot, unless the machine itself stalled beside it.
  auto late = machine.late();  // per reference loop (one per CPU): merged in deadline order
  std::sort(late.begin(), late.end(),
            [](const auto& a, const auto& b) { return a.deadline_ns < b.deadline_ns; });
  int64_t last_stall_ns = -1;
  for (const auto& l : late) {
    out.stall_ms = std::max(out.stall_ms, l.late_ns * 1e-6);
    // A stall of >= 5 ms (a whole 200 Hz slot) may leave that many samples with a stale flag,
    // plus the sample at each end; late reference cycles within 100 ms are one stall.
    if (l.late_ns < 5'000'000) continue;
    if (last_stall_ns < 0 || l.deadline_ns - last_stall_ns > 100'000'000) {
      out.stall_samples += static_cast<int>(l.late_ns / 5'000'000) + 2;
    }
    last_stall_ns = l.deadline_ns;
  }
  out.missed_slots = clog.find(" 0 missed slots") == std::string::npos;
  if (out.missed_slots) {
    EXPECT_GE(out.stall_ms, 5.0) << "missed slots while the reference loops were on time\n" << clog;
  }
  EXPECT_NE(clog.find("(0 malformed)"), std::string::npos) << clog;
  EXPECT_NE(clog.find("dds    write failures 0"), std::string::npos) << clog;
  EXPECT_NE(clog.find("0 dropped"), std::string::npos) << clog;
  EXPECT_EQ(sub.exit_code, 0) << sub.output;
  std::printf("%s", sub.output.c_str());

  // The same motion with `--devices emulated` (lockstep on the same rig, seed and script).
  const at::Result ref =
      at::run(std::string(OPENMASTER_EXE) + " console --devices emulated --scenario bench " +
              "--duration 60 --seed " + seed + " --out '" + (dir_ / "emu").string() + "'");
  ASSERT_EQ(ref.exit_code, 0) << ref.output;
  const std::array<double, 2> ref_mm = printed_est_rms_mm(ref.output);

  const std::vector<TruthSample> truth = read_truth(dir_ / "truth.csv");
  ASSERT_GT(truth.size(), 50'000u);
  const openmaster::analysis::SessionData d =
      openmaster::analysis::read_session(dir_ / "hw" / "session.mcap");
  ASSERT_EQ(d.hands.size(), 2u);
  for (std::size_t h = 0; h < 2; ++h) {
    const auto& m = d.hands[h].master;
    ASSERT_GT(m.size(), 11'500u) << d.hands[h].side;
    // Every sample after the first second carries fresh arm, wrist and grasp data (a lost or
    // late frame clears its flag).
    int bad = 0;
    std::array<int, 4> missing{};  // per flag: valid, wrist, grasp, arm
    std::size_t first_bad = 0;
    std::size_t last_bad = 0;
    for (std::size_t i = 200; i < m.size(); ++i) {
      if ((m.flags[i] & 0x0F) == 0x0F) continue;
      if (bad++ == 0) first_bad = i;
      last_bad = i;
      for (std::size_t b = 0; b < 4; ++b) missing[b] += (m.flags[i] & (1U << b)) == 0;
    }
    out.not_ok[h] = bad;
    std::printf(
        "%s: %d samples after the first second without all of valid/arm/wrist/grasp (missing "
        "valid %d, wrist %d, grasp %d, arm %d; samples %zu..%zu)\n",
        d.hands[h].side.c_str(), bad, missing[0], missing[1], missing[2], missing[3], first_bad,
        last_bad);
    int n = 0;
    const double rms_mm = tracking_rms(m, truth, h, n) * 1e3;
    std::printf(
        "%s: tool point vs the rig's truth over %d samples: %.4f mm RMS (hardware, wall clock); "
        "%.4f mm RMS with --devices emulated\n",
        d.hands[h].side.c_str(), n, rms_mm, ref_mm[h]);
    EXPECT_GT(n, 11'000);
    ASSERT_GE(ref_mm[h], 0.0) << ref.output;
    out.rms_mm[h] = rms_mm - ref_mm[h];  // the excess over the emulated mode's figure
  }
}

// The tracking bound holds on a run the machine did not stall. A run in which the console's loop
// missed slots while the bare reference loops beside it were late too (the machine stalled, as
// this VM does for up to ~100 ms) and the bound failed is followed by another, up to three runs;
// one must meet it (issue 19: proven, not assumed). A CI run stalled in two runs in a row (7 and 8
// missed slots, 24 ms), the second 3 % over the bound. Samples without every flag are allowed
// only as many as the stalls the reference loops measured explain (the hand's own stale checks
// see a stall too).
TEST_F(ConsoleHardware, SixtySecondsOnTheEmulatedRigTrackLikeTheEmulatedMode) {
  // Samples without every flag only as many as the machine's measured stalls explain.
  const auto ok = [](const Session& r) {
    return r.rms_mm[0] <= 0.1 && r.rms_mm[1] <= 0.1 && r.not_ok[0] <= r.stall_samples &&
           r.not_ok[1] <= r.stall_samples;
  };
  constexpr int kRuns = 3;
  for (int run = 1; run <= kRuns; ++run) {
    Session s;
    const std::string tag = std::to_string(run);
    sixty_second_session(dir_ / ("run" + tag), domain_, run == 1 ? ns_ : ns_ + "_" + tag, s);
    if (HasFatalFailure()) return;
    if (ok(s)) return;
    const bool stalled = s.missed_slots && s.stall_ms >= 5.0;
    if (!stalled || run == kRuns) {
      ADD_FAILURE() << "run " << run << ": tracking " << s.rms_mm[0] << " / " << s.rms_mm[1]
                    << " mm RMS above the emulated mode's (bound 0.1), " << s.not_ok[0] << " / "
                    << s.not_ok[1] << " samples not ok (" << s.stall_samples
                    << " explained by stalls), "
                    << (stalled ? "the machine stalled in every run" : "the machine did not stall");
      return;
    }
    std::printf(
        "run %d: the machine stalled (%.1f ms); tracking %.4f / %.4f mm RMS above the emulated "
        "mode's, %d / %d samples not ok: once more\n",
        run, s.stall_ms, s.rms_mm[0], s.rms_mm[1], s.not_ok[0], s.not_ok[1]);
  }
}

// The stops through the emulate process: SIGTERM, an e-stop from the command file (as the page
// sends it), and an exception thrown from the 200 Hz cycle after activation
// (--inject-exception-after). Each is named on exit and leaves both emulated arms disabled; the
// e-stop's frame reaches the emulated PiPERs and the wrist motors get their motor-off command.
// One stop case against its own emulate process: 0 when the stop was `how`, 1 when a machine
// stall beside it (>= 15 ms, seen by the bare reference loops) tripped a drive's watchdog first
// (the console then stopped on the fault — the arms are checked disabled all the same), and a
// test failure otherwise.
int stop_case(const fs::path& dir, const std::string& how, int attempt) {
  const std::string tag = how + "-" + std::to_string(attempt);
  const fs::path dev = dir / ("devices-" + tag);
  at::Proc emu({"emulate", "--rig", "--scenario", "bench", "--seed", "5", "--dir", dev.string(),
                "--rt-priority", std::to_string(kEmulateRt)},
               dir / ("emulate-" + tag + ".log"));
  EXPECT_FALSE(emu.wait_line("emulate: ready", 60.0).empty()) << emu.log();
  const fs::path commands = dir / ("commands-" + tag);
  std::ofstream(commands).flush();
  at::MachineStallWatch machine(kEmulateRt + 1);
  std::vector<std::string> args = {"console",
                                   "--devices",
                                   "hardware",
                                   "--config",
                                   (dev / "devices.yaml").string(),
                                   "--right",
                                   (dev / "leader_right.yaml").string(),
                                   "--left",
                                   (dev / "leader_left.yaml").string(),
                                   "--commands",
                                   commands.string(),
                                   "--rt-priority",
                                   std::to_string(kConsoleRt)};
  if (how == "exception") {
    args.insert(args.end(), {"--inject-exception-after", "3"});  // past the 1.5 s ramp
  }
  at::Proc console(args, dir / ("console-" + tag + ".log"));
  EXPECT_FALSE(console.wait_line("status t_s=", 60.0).empty()) << console.log();
  std::this_thread::sleep_for(std::chrono::seconds(3));  // past the 1.5 s ramp
  if (how == "signal") {
    console.signal(SIGTERM);
  } else if (how == "e-stop") {
    std::ofstream(commands, std::ios::app) << R"({"cmd":"estop","side":"both"})"
                                           << "\n";
  }
  const int code = console.wait_exit(30.0);
  machine.stop();
  double stall_ms = 0.0;
  for (const auto& l : machine.late()) stall_ms = std::max(stall_ms, l.late_ns * 1e-6);
  const std::string clog = console.log();
  const bool stalled_fault = code != 0 &&
                             clog.find("console: stopped: fault") != std::string::npos &&
                             clog.find("watchdog") != std::string::npos && stall_ms >= 15.0;
  if (!stalled_fault) {
    EXPECT_EQ(code, how == "exception" ? 1 : 0) << clog;  // an exception is a failed run
    EXPECT_NE(clog.find("console: stopped: " + how), std::string::npos) << clog;
    if (how == "exception") {
      EXPECT_NE(clog.find("exception in the cycle: injected by --inject-exception-after"),
                std::string::npos)
          << clog;
    }
  } else {
    std::printf("%s: a %.1f ms machine stall tripped a drive watchdog first\n", tag.c_str(),
                stall_ms);
  }
  emu.signal(SIGTERM);
  EXPECT_EQ(emu.wait_exit(20.0), 0) << emu.log();
  const std::string elog = emu.log();
  for (const char* hand : {"0", "1"}) {
    const std::string at_end = std::string("emulate: hand ") + hand + " at the end: ";
    const std::size_t p = elog.find(at_end);
    if (p == std::string::npos) {
      ADD_FAILURE() << elog;
      continue;
    }
    const std::string line = elog.substr(p, elog.find('\n', p) - p);
    std::printf("%s: %s\n", tag.c_str(), line.c_str());
    EXPECT_NE(line.find("drives enabled 0/6"), std::string::npos) << line;
    if (stalled_fault) continue;
    if (how == "e-stop") {
      EXPECT_NE(line.find("e-stop engaged"), std::string::npos) << line;
      EXPECT_NE(line.find("motor-off commands 1 / 1"), std::string::npos) << line;
    } else {
      EXPECT_NE(line.find("e-stop released"), std::string::npos) << line;
    }
  }
  return stalled_fault ? 1 : 0;
}

TEST_F(ConsoleHardware, ASignalAnEStopAndAnExceptionEachLeaveTheEmulatedArmsDisabledAndSayWhy) {
  for (const std::string how : {"signal", "e-stop", "exception"}) {
    // A case a machine stall cut short runs once more, and that run must be the stop asked for.
    if (stop_case(dir_, how, 1) == 1) {
      EXPECT_EQ(stop_case(dir_, how, 2), 0) << how;
    }
  }
}

}  // namespace
