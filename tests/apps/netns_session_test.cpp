// Two hosts on one machine (issue 22 item 4): two network namespaces joined by a veth pair,
// created and deleted by the test itself, each end's CycloneDDS confined to its veth (interface
// = the veth, multicast off, unicast peer = the other namespace's address), as on two machines
// with a dedicated link (docs/deployment.md).
//   1. `openmaster link-bench` with the echo peer in the other namespace delivers every sample
//      at 200 Hz.
//   2. A console/follower bench session across the namespaces tracks within 10 % of the same
//      session over loopback, run just before it in the same test.
// Needs root (ip netns add, veth pairs, setns); without it the tests fail and say so (CI treats
// a skipped test as a failure: a missing prerequisite must be visible).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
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

constexpr const char* kNsPrefix = "omtest-";  // omtest-<pid>-<a|b>: <pid> is the test process

// Deletes namespaces a killed earlier run left behind (ctest's timeout kills with SIGKILL, which
// no cleanup survives): omtest-<pid>-* whose process no longer exists.
void remove_stale_namespaces() {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/run/netns", ec)) {
    const std::string name = e.path().filename().string();
    if (name.rfind(kNsPrefix, 0) != 0) continue;
    const pid_t pid = static_cast<pid_t>(std::atol(name.c_str() + std::strlen(kNsPrefix)));
    if (pid <= 0 || pid == getpid() || kill(pid, 0) == 0 || errno != ESRCH) continue;
    (void)run("ip netns del '" + name + "'");
  }
}

// Two network namespaces A and B with a veth pair between them (10.77.0.1/30 in A, .2 in B),
// loopback up in each; both deleted (with the pair) when this goes out of scope.
class NetnsPair {
 public:
  // Empty `error` when the pair is up; else what failed, with the command's output.
  explicit NetnsPair(std::string& error) {
    const std::string tag = kNsPrefix + std::to_string(getpid());
    a = tag + "-a";
    b = tag + "-b";
    if_a = "omta" + std::to_string(getpid());  // interface names: at most 15 characters
    if_b = "omtb" + std::to_string(getpid());
    if (geteuid() != 0) {
      error = "the two-namespace tests need root (ip netns add, veth pairs, setns); euid " +
              std::to_string(geteuid());
      return;
    }
    if (run("command -v ip").exit_code != 0) {
      error = "the 'ip' command (Debian package iproute2) is not installed";
      return;
    }
    remove_stale_namespaces();
    const std::vector<std::string> steps{
        "ip netns add " + a,
        "ip netns add " + b,
        "ip link add " + if_a + " type veth peer name " + if_b,
        "ip link set " + if_a + " netns " + a,
        "ip link set " + if_b + " netns " + b,
        "ip -n " + a + " addr add " + addr_a + "/30 dev " + if_a,
        "ip -n " + b + " addr add " + addr_b + "/30 dev " + if_b,
        "ip -n " + a + " link set lo up",
        "ip -n " + b + " link set lo up",
        "ip -n " + a + " link set " + if_a + " up",
        "ip -n " + b + " link set " + if_b + " up",
    };
    for (const auto& s : steps) {
      const Result r = run(s);
      if (r.exit_code != 0) {
        error = "'" + s + "' failed (exit " + std::to_string(r.exit_code) + "): " + r.output;
        return;
      }
    }
  }
  ~NetnsPair() {
    for (const std::string& ns : {a, b}) {
      if (fs::exists("/run/netns/" + ns)) (void)run("ip netns del '" + ns + "'");
    }
  }
  NetnsPair(const NetnsPair&) = delete;
  NetnsPair& operator=(const NetnsPair&) = delete;

  // The `dds` section of one end: its veth, the other end's address as its only peer.
  [[nodiscard]] static std::string dds_yaml(const std::string& iface, const std::string& peer) {
    return "dds:\n  network_interface: " + iface + "\n  peers: [" + peer +
           "]\n  allow_multicast: false\n";
  }

  std::string a, b, if_a, if_b;
  std::string addr_a = "10.77.0.1", addr_b = "10.77.0.2";
};

// This thread in network namespace `name` while the object lives: the processes it forks
// meanwhile (app_test::Proc) start there. Throws when the namespace cannot be entered.
class InNetns {
 public:
  explicit InNetns(const std::string& name) {
    self_ = open("/proc/thread-self/ns/net", O_RDONLY | O_CLOEXEC);
    const std::string path = "/run/netns/" + name;
    const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
    const bool ok = self_ >= 0 && fd >= 0 && setns(fd, CLONE_NEWNET) == 0;
    const int err = errno;
    if (fd >= 0) close(fd);
    if (!ok) {
      if (self_ >= 0) close(self_);
      throw std::runtime_error("cannot enter network namespace " + path + ": " +
                               std::strerror(err));
    }
  }
  ~InNetns() {
    if (setns(self_, CLONE_NEWNET) != 0) std::abort();  // never run on in the wrong namespace
    close(self_);
  }
  InNetns(const InNetns&) = delete;
  InNetns& operator=(const InNetns&) = delete;

 private:
  int self_ = -1;
};

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p);
  f << text;
  ASSERT_TRUE(f.good()) << "cannot write " << p;
}

class NetnsLink : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() /
           ("openmaster_netnstest_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    domain_ = std::to_string(100 + (getpid() + 7 * static_cast<int>(name.size())) % 120);
    ns_ = "netnstest_" + std::to_string(getpid());
    std::string error;
    pair_ = std::make_unique<NetnsPair>(error);
    ASSERT_TRUE(error.empty()) << error;
    yaml_a_ = dir_ / "dds_a.yaml";
    yaml_b_ = dir_ / "dds_b.yaml";
    write_file(yaml_a_, NetnsPair::dds_yaml(pair_->if_a, pair_->addr_b));
    write_file(yaml_b_, NetnsPair::dds_yaml(pair_->if_b, pair_->addr_a));
  }
  void TearDown() override {
    pair_.reset();
    if (!HasFailure()) fs::remove_all(dir_);
  }
  fs::path dir_, yaml_a_, yaml_b_;
  std::string domain_, ns_;
  std::unique_ptr<NetnsPair> pair_;
};

TEST_F(NetnsLink, LinkBenchDeliversEverySampleAcrossTheVethPair) {
  const fs::path json = dir_ / "netns.json";
  const Result r =
      run("ip netns exec " + pair_->b + " " + OPENMASTER_EXE +
          " link-bench --rate 200 --duration 5 --no-ddsperf --rt-priority 20 " + "--domain " +
          domain_ + " --config '" + yaml_b_.string() + "' --echo-config '" + yaml_a_.string() +
          "' --echo-netns " + pair_->a + " --json '" + json.string() + "'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = load(json);
  std::printf("%s\n", r.output.c_str());
  EXPECT_EQ(j["sent"], 1001);
  EXPECT_EQ(j["delivered"], 1001) << j.dump(2);
  EXPECT_EQ(j["lost"], 0);
  EXPECT_EQ(j["round_trips"], 1001) << j.dump(2);
  EXPECT_EQ(j["write_failures"], 0);
  // Each end on its own veth with the other end as its peer, the echo in the other namespace.
  EXPECT_EQ(j["route"]["ping"], pair_->if_b + " -> " + pair_->addr_a);
  EXPECT_EQ(j["route"]["echo"], pair_->if_a + " -> " + pair_->addr_b);
  EXPECT_EQ(j["route"]["echo_netns"], pair_->a);
}

// ---------------------------------------------------------------------------------------------
// Console/follower bench session: loopback, then across the namespaces.

// SCHED_FIFO priorities as in dds_session_test.cpp: the follower's 1 kHz loop above the
// console's 200 Hz loop.
constexpr int kConsoleRt = 10;
constexpr int kFollowerRt = 20;
constexpr const char* kSeed = "5";
constexpr const char* kDuration = "10";  // simulated = wall seconds (--realtime)

// Where one end runs: its network namespace ("" = this one) and its `dds` YAML ("" = defaults:
// loopback).
struct End {
  std::string netns;
  fs::path yaml;
};

std::unique_ptr<Proc> start(const End& end, const std::vector<std::string>& args,
                            const fs::path& log) {
  std::vector<std::string> a = args;
  if (!end.yaml.empty()) {
    a.emplace_back("--config");
    a.push_back(end.yaml.string());
  }
  if (end.netns.empty()) return std::make_unique<Proc>(a, log);
  const InNetns in(end.netns);
  return std::make_unique<Proc>(a, log);
}

// One session's outcome.
struct BenchRun {
  nlohmann::json analysis;  // `openmaster analyze` of the follower's recording (summary.json)
  std::string console_log;
  std::vector<std::string> holds;  // a hand held while the console still streamed: what, when
  bool machine_stalled = true;     // every such hold came with a stall of the machine itself
};

// Holds of a hand while the console still streamed, from the follower's recording: after the
// hand first engaged, a fault before the last master state arrived (the last fault comes after
// the console exited: the stale window then holds the hand, as specified). A hold excuses a
// second run only when the machine is proven to have stalled the process that went quiet,
// measured by bare reference loops (app_test::MachineStallWatch) at two priorities:
//  - the follower's loop did not run (a gap between its recorded cycles over 3 ms): a loop one
//    priority above the follower was late by that gap less 3 ms (as in dds_session_test.cpp);
//  - the follower ran but the stream was silent: a loop at the console's own priority was late,
//    within the silence, by the silence less 8 ms (one 5-ms console period and 3 ms).
struct Watches {
  const openmaster::app_test::MachineStallWatch& above_follower;
  const openmaster::app_test::MachineStallWatch& at_console;
};

void find_holds(const fs::path& mcap, const Watches& w, BenchRun& out) {
  const openmaster::analysis::SessionData d = openmaster::analysis::read_session(mcap);
  ASSERT_EQ(d.hands.size(), 2u);
  constexpr auto kEngaged = static_cast<uint8_t>(openmaster::link::AdapterState::kEngaged);
  constexpr auto kFault = static_cast<uint8_t>(openmaster::link::AdapterState::kFault);
  for (const auto& h : d.hands) {
    const auto& st = h.follower.adapter_state;
    const auto& t = h.follower.tip_F.t_ns;
    const auto& rx = h.received.received_ns;
    ASSERT_FALSE(rx.empty()) << h.side;
    std::size_t i = 0;
    while (i < st.size() && st[i] != kEngaged) ++i;
    ASSERT_LT(i, st.size()) << h.side << " never engaged";
    while (i < st.size() && st[i] != kFault) ++i;
    if (i >= st.size() || t[i] > rx.back()) continue;
    std::size_t g = i;  // the follower's longest gap between recorded cycles before the hold
    for (std::size_t k = i > 50 ? i - 50 : 1; k <= i; ++k) {
      if (t[k] - t[k - 1] > t[g] - t[g - 1]) g = k;
    }
    const double gap_ms = static_cast<double>(t[g] - t[g - 1]) * 1e-6;
    const auto before = std::upper_bound(rx.begin(), rx.end(), t[i]);
    const int64_t last_rx = before == rx.begin() ? t[i] : *(before - 1);
    const double silence_ms = static_cast<double>(t[i] - last_rx) * 1e-6;
    bool stalled = false;
    std::string why;
    if (gap_ms > 3.0) {
      const double late_ms =
          static_cast<double>(w.above_follower.worst_in(t[g - 1], t[i] + 30'000'000).late_ns) *
          1e-6;
      stalled = late_ms >= gap_ms - 3.0;
      why = "the follower's loop did not run for " + std::to_string(gap_ms) +
            " ms; a reference loop above it was late by up to " + std::to_string(late_ms) + " ms";
    } else {
      const double late_ms =
          static_cast<double>(w.at_console.worst_in(last_rx, t[i]).late_ns) * 1e-6;
      stalled = late_ms >= silence_ms - 8.0;
      why = "the follower ran, the stream was silent for " + std::to_string(silence_ms) +
            " ms; a reference loop at the console's priority was late by up to " +
            std::to_string(late_ms) + " ms within it";
    }
    out.machine_stalled = out.machine_stalled && stalled;
    out.holds.push_back(
        h.side + " held at t=" + std::to_string(static_cast<double>(t[i] - t.front()) * 1e-9) +
        " s while the console streamed: " + why + " — " +
        (stalled ? "the machine stalled" : "the machine did not stall"));
  }
}

class NetnsSession : public NetnsLink {
 protected:
  // One follower + console bench session (files under dir_/<tag>) with the machine's reference
  // loops beside it; fatal failures for a process that does not start, exit cleanly or analyse.
  void run_bench(const std::string& tag, const End& follower_end, const End& console_end,
                 BenchRun& out) const {
    const std::string rt_c = std::to_string(kConsoleRt), rt_f = std::to_string(kFollowerRt);
    openmaster::app_test::MachineStallWatch above_follower(kFollowerRt + 1);
    openmaster::app_test::MachineStallWatch at_console(kConsoleRt);
    const fs::path fdir = dir_ / ("follower_" + tag);
    const auto follower = start(follower_end,
                                {"follower", "--out", fdir.string(), "--duration", "0", "--domain",
                                 domain_, "--namespace", ns_ + tag, "--rt-priority", rt_f},
                                dir_ / ("follower_" + tag + ".log"));
    ASSERT_FALSE(follower->wait_line("follower: 1 kHz", 60.0).empty()) << follower->log();
    const auto console =
        start(console_end,
              {"console",       "--devices", "sim",      "--scenario",  "bench",       "--duration",
               kDuration,       "--seed",    kSeed,      "--transport", "dds",         "--realtime",
               "--dds-wait",    "60",        "--domain", domain_,       "--namespace", ns_ + tag,
               "--rt-priority", rt_c},
              dir_ / ("console_" + tag + ".log"));
    ASSERT_EQ(console->wait_exit(120.0), 0) << console->log() << follower->log();
    above_follower.stop();
    at_console.stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    follower->signal(SIGTERM);
    ASSERT_EQ(follower->wait_exit(30.0), 0) << follower->log();
    out.console_log = console->log();
    EXPECT_NE(out.console_log.find("dds    write failures 0"), std::string::npos)
        << out.console_log;
    const fs::path an = dir_ / ("analysis_" + tag);
    const Result a =
        run(std::string(OPENMASTER_EXE) + " analyze '" + (fdir / "session.mcap").string() +
            "' --out '" + an.string() + "' --quiet");
    ASSERT_EQ(a.exit_code, 0) << a.output;
    out.analysis = load(an / "summary.json");
    find_holds(fdir / "session.mcap", Watches{above_follower, at_console}, out);
  }
  // run_bench, and once more only when the first run held a hand and every hold is proven a
  // stall of the machine (docs/testing.md, "No retry that excuses a defect"); any other hold
  // fails the test. The run that counts is returned in `out`.
  void run_bench_checked(const std::string& tag, const End& follower_end, const End& console_end,
                         BenchRun& out) const {
    run_bench(tag, follower_end, console_end, out);
    if (::testing::Test::HasFatalFailure() || out.holds.empty()) return;
    if (!out.machine_stalled) {
      for (const auto& h : out.holds) ADD_FAILURE() << tag << ": " << h;
      return;
    }
    for (const auto& h : out.holds) {
      std::printf("%s: a machine stall held a hand (running the session once more): %s\n",
                  tag.c_str(), h.c_str());
    }
    out = BenchRun{};
    run_bench(tag + "_again", follower_end, console_end, out);
    for (const auto& h : out.holds) ADD_FAILURE() << tag << " (after a machine stall): " << h;
  }
};

TEST_F(NetnsSession, BenchAcrossTheVethPairTracksWithinTenPercentOfLoopback) {
  const auto t0 = std::chrono::steady_clock::now();
  BenchRun lo_run, ns_run;
  run_bench_checked("lo", End{}, End{}, lo_run);
  if (HasFatalFailure()) return;
  // The follower in A, the console in B, each confined to its veth.
  run_bench_checked("ns", End{pair_->a, yaml_a_}, End{pair_->b, yaml_b_}, ns_run);
  if (HasFatalFailure()) return;
  const nlohmann::json& lo = lo_run.analysis;
  const nlohmann::json& ns = ns_run.analysis;
  const std::string& lo_log = lo_run.console_log;
  const std::string& ns_log = ns_run.console_log;
  // The console said where its DDS traffic went.
  EXPECT_NE(ns_log.find("interface " + pair_->if_b), std::string::npos) << ns_log;
  EXPECT_NE(lo_log.find("interface lo"), std::string::npos) << lo_log;

  for (const char* side : {"right", "left"}) {
    const auto& l = lo[side];
    const auto& n = ns[side];
    std::printf(
        "%s: loopback / two namespaces: delay %.2f / %.2f ms, tip error raw mean %.4f / %.4f mm, "
        "aligned mean %.4f / %.4f mm, RCM p99 %.3f / %.3f mm, master states lost %d / %d\n",
        side, l["delay_ms"].get<double>(), n["delay_ms"].get<double>(),
        l["tip_error_mm"]["raw_mean"].get<double>(), n["tip_error_mm"]["raw_mean"].get<double>(),
        l["tip_error_mm"]["aligned_mean"].get<double>(),
        n["tip_error_mm"]["aligned_mean"].get<double>(), l["rcm_deviation_mm"]["p99"].get<double>(),
        n["rcm_deviation_mm"]["p99"].get<double>(), l["timing"]["master_state"]["lost"].get<int>(),
        n["timing"]["master_state"]["lost"].get<int>());
    EXPECT_EQ(l["timing"]["master_state"]["lost"], 0) << side << " (loopback)";
    EXPECT_EQ(n["timing"]["master_state"]["lost"], 0) << side << " (two namespaces)";
    // Tracking: the same motion (same seed) through the same controllers; only the link
    // differs (a veth pair instead of loopback, both in-kernel): the fitted delay and the tip
    // error within 10 % of loopback. Measured in 6 runs without a hold: delay 0.1–2.3 % (the
    // fit's resolution on a 10 s run is a few ms of its ~218 ms), tip error mean 0.1–7.4 %, as
    // far apart as two loopback sessions of different runs (raw mean 1.72–2.03 mm): the margin
    // is the real-time follower's run-to-run spread, not the link.
    EXPECT_LE(std::abs(n["delay_ms"].get<double>() - l["delay_ms"].get<double>()),
              0.10 * l["delay_ms"].get<double>())
        << side << " delay_ms: two namespaces " << n["delay_ms"] << ", loopback " << l["delay_ms"];
    for (const char* k : {"raw_mean", "aligned_mean"}) {
      const double want = l["tip_error_mm"][k].get<double>();
      const double got = n["tip_error_mm"][k].get<double>();
      EXPECT_LE(std::abs(got - want), 0.10 * want)
          << side << " tip_error_mm." << k << ": two namespaces " << got << " mm, loopback " << want
          << " mm";
    }
  }
  std::printf("both sessions: %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

}  // namespace
