// Two hosts on one machine (issue 22 item 4): two network namespaces joined by a veth pair,
// created and deleted by the test itself, each end's CycloneDDS confined to its veth (interface
// = the veth, multicast off, unicast peer = the other namespace's address), as on two machines
// with a dedicated link (docs/deployment.md). Nothing leaves the machine: both ends of the pair
// are in namespaces of this test, and the loopback runs use the defaults (interface lo).
//   1. `openmaster link-bench` with the echo peer in the other namespace delivers every sample
//      at 200 Hz; its round trip and dead time are printed beside a loopback run's.
//   2. A console/follower bench session across the namespaces tracks the console's motion within
//      10 % of the same session over loopback, run just before it in the same test.
// Needs root (ip netns add, veth pairs, setns) and the `ip` command (iproute2); without either
// the tests fail and say which (a skipped test would hide that the suite could not run them).
// They run alone (test_apps_netns, RUN_SERIAL in CMakeLists.txt).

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
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "analysis/session_reader.hpp"
#include "analysis/tracking.hpp"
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
// no cleanup survives): omtest-<pid>-* whose process no longer exists. Their veth pair goes with
// them.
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

// What the two-namespace tests need and this machine lacks ("" when nothing is missing).
std::string missing_prerequisites() {
  std::string why;
  if (geteuid() != 0) {
    why =
        "the two-namespace tests need root (ip netns add, veth pairs, setns); this runs as euid " +
        std::to_string(geteuid());
  }
  if (run("command -v ip").exit_code != 0) {
    if (!why.empty()) why += "; ";
    why += "missing test tool: ip (not found on PATH=" +
           std::string(std::getenv("PATH") != nullptr ? std::getenv("PATH") : "") +
           "; scripts/install-deps installs the Debian package iproute2)";
  }
  return why;
}

// Two network namespaces A and B with a veth pair between them (10.77.0.1/30 in A, .2 in B, MTU
// 1500), loopback up in each; both deleted (with the pair) when this goes out of scope.
class NetnsPair {
 public:
  // Empty `error` when the pair is up; else what is missing or failed, with the command's output.
  explicit NetnsPair(std::string& error) {
    const std::string tag = kNsPrefix + std::to_string(getpid());
    a = tag + "-a";
    b = tag + "-b";
    if_a = "omta" + std::to_string(getpid());  // interface names: at most 15 characters
    if_b = "omtb" + std::to_string(getpid());
    error = missing_prerequisites();
    if (!error.empty()) return;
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
    std::string error;
    pair_ = std::make_unique<NetnsPair>(error);
    ASSERT_TRUE(error.empty()) << error;
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() /
           ("openmaster_netnstest_" + name + "_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    domain_ = std::to_string(100 + (getpid() + 7 * static_cast<int>(name.size())) % 120);
    ns_ = "netnstest_" + std::to_string(getpid());
    yaml_a_ = dir_ / "dds_a.yaml";
    yaml_b_ = dir_ / "dds_b.yaml";
    write_file(yaml_a_, NetnsPair::dds_yaml(pair_->if_a, pair_->addr_b));
    write_file(yaml_b_, NetnsPair::dds_yaml(pair_->if_b, pair_->addr_a));
  }
  void TearDown() override {
    pair_.reset();
    if (!HasFailure() && !dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_, yaml_a_, yaml_b_;
  std::string domain_, ns_;
  std::unique_ptr<NetnsPair> pair_;
};

TEST_F(NetnsLink, LinkBenchDeliversEverySampleAcrossTheVethPair) {
  const std::string common = std::string(OPENMASTER_EXE) +
                             " link-bench --rate 200 --duration 5 --no-ddsperf --rt-priority 20 "
                             "--domain " +
                             domain_;
  // Loopback first (both ends here, the defaults: interface lo), as the figures to print beside.
  const fs::path lo_json = dir_ / "loopback.json";
  const Result lo_r = run(common + " --json '" + lo_json.string() + "'");
  ASSERT_EQ(lo_r.exit_code, 0) << lo_r.output;
  // The ping in B, the echo in A, each on its veth with the other end as its only peer.
  const fs::path ns_json = dir_ / "netns.json";
  const Result ns_r = run("ip netns exec " + pair_->b + " " + common + " --config '" +
                          yaml_b_.string() + "' --echo-config '" + yaml_a_.string() +
                          "' --echo-netns " + pair_->a + " --json '" + ns_json.string() + "'");
  ASSERT_EQ(ns_r.exit_code, 0) << ns_r.output;
  const nlohmann::json lo = load(lo_json);
  const nlohmann::json ns = load(ns_json);
  const auto us = [](const nlohmann::json& v) { return v.get<double>(); };
  std::printf("link-bench, 200 Hz x 5 s          loopback               two namespaces (veth)\n");
  std::printf("  route (ping)                     %-22s %s\n",
              lo["route"]["ping"].get<std::string>().c_str(),
              ns["route"]["ping"].get<std::string>().c_str());
  std::printf("  delivered / sent                 %4d / %-15d %d / %d\n",
              lo["delivered"].get<int>(), lo["sent"].get<int>(), ns["delivered"].get<int>(),
              ns["sent"].get<int>());
  std::printf("  RTT p50 / p99 / max, us          %5.0f / %5.0f / %-6.0f %5.0f / %5.0f / %.0f\n",
              us(lo["rtt_us"]["p50"]), us(lo["rtt_us"]["p99"]), us(lo["rtt_us"]["max"]),
              us(ns["rtt_us"]["p50"]), us(ns["rtt_us"]["p99"]), us(ns["rtt_us"]["max"]));
  for (const char* kind : {"event", "scheduled"}) {
    const auto& l = lo["dead_time_us"][kind];
    const auto& n = ns["dead_time_us"][kind];
    std::printf("  dead time %-9s p50 / p99, us  %5.0f / %-14.0f %5.0f / %.0f\n", kind,
                us(l["p50"]), us(l["p99"]), us(n["p50"]), us(n["p99"]));
  }
  std::printf("  load average before              %-22s %s\n",
              lo["load_average"]["before"].get<std::string>().c_str(),
              ns["load_average"]["before"].get<std::string>().c_str());
  for (const auto* j : {&lo, &ns}) {
    const char* which = j == &lo ? "loopback" : "two namespaces";
    // 200 Hz x 5 s and the sample at t = 0: 1001, every one delivered and echoed (reliable QoS:
    // a loss is a defect of the link's set-up, not noise).
    EXPECT_EQ((*j)["sent"], 1001) << which;
    EXPECT_EQ((*j)["delivered"], 1001) << which << "\n" << j->dump(2);
    EXPECT_EQ((*j)["lost"], 0) << which;
    EXPECT_EQ((*j)["duplicated"], 0) << which;
    EXPECT_EQ((*j)["reordered"], 0) << which;
    EXPECT_EQ((*j)["round_trips"], 1001) << which << "\n" << j->dump(2);
    EXPECT_EQ((*j)["write_failures"], 0) << which;
  }
  // Each end on its own veth with the other end as its peer, the echo in the other namespace.
  EXPECT_EQ(ns["route"]["ping"], pair_->if_b + " -> " + pair_->addr_a);
  EXPECT_EQ(ns["route"]["echo"], pair_->if_a + " -> " + pair_->addr_b);
  EXPECT_EQ(ns["route"]["echo_netns"], pair_->a);
  EXPECT_EQ(lo["route"]["ping"].get<std::string>().rfind("lo ", 0), 0u) << lo["route"];
}

// ---------------------------------------------------------------------------------------------
// Console/follower bench session: loopback, then across the namespaces.

// SCHED_FIFO priorities as in dds_session_test.cpp: the follower's 1 kHz loop above the
// console's 200 Hz loop; the machine's reference loops one above both.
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

// Tracking of the console's motion as it was published, per hand: the follower's engaged tip
// targets, each placed at the publication time of the master state it came from (the console's
// clock, which is this machine's CLOCK_MONOTONIC in every namespace), against the measured tip
// (analysis::analyze_tracking, as `openmaster analyze` does with the targets at the time the
// follower computed them). The link's latency and jitter and the follower's 1 kHz tick are
// inside this delay and these errors; in analyze's figures (target time → tip) they are not.
struct HandFigures {
  openmaster::analysis::TrackingResult published;
  openmaster::analysis::ErrorStats dead_time;  // publication → target update, s
  std::size_t received = 0;
};

struct Hold {
  std::string text;
  bool machine_stalled = false;
};

// One session's outcome.
struct BenchRun {
  nlohmann::json analysis;  // `openmaster analyze` of the follower's recording (summary.json)
  std::string console_log;
  std::map<std::string, HandFigures> hands;  // "right", "left"
  std::vector<Hold> holds;                   // a hand held while the console still streamed
  int64_t major_faults = 0;                  // the follower's loop thread over the session
  std::string others;  // real-time threads of other processes at the session's start and end
};

// Real-time threads (SCHED_FIFO, SCHED_RR) of user processes other than this test's and
// `except`, per process: e.g. another session's processes, which take the CPU from this
// session's at the same priority (kernel threads are left out). "" when there are none.
std::string other_realtime_threads(const std::vector<pid_t>& except) {
  std::string out;
  std::error_code ec;
  for (const auto& p : fs::directory_iterator("/proc", ec)) {
    const std::string pid = p.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
    const auto id = static_cast<pid_t>(std::atol(pid.c_str()));
    if (id == getpid() || std::find(except.begin(), except.end(), id) != except.end()) continue;
    std::string comm;
    std::map<std::string, int> threads;  // "FIFO 20" -> how many
    std::error_code ec2;
    for (const auto& task : fs::directory_iterator(p.path() / "task", ec2)) {
      const std::string stat = openmaster::app_test::slurp(task.path() / "stat");
      const auto open = stat.find('(');
      const auto close = stat.rfind(')');
      if (open == std::string::npos || close == std::string::npos) continue;
      std::istringstream in(stat.substr(close + 2));
      std::vector<std::string> f;
      for (std::string x; in >> x;) f.push_back(x);
      // Fields from 3 (state): ppid is field 4, rt_priority 40, policy 41 (proc(5)).
      if (f.size() < 39 || f[4 - 3] == "2" || id == 2) break;  // a kernel thread
      const int policy = std::atoi(f[41 - 3].c_str());
      if (policy != 1 && policy != 2) continue;
      if (comm.empty()) comm = stat.substr(open + 1, close - open - 1);
      ++threads[(policy == 1 ? "FIFO " : "RR ") + f[40 - 3]];
    }
    if (threads.empty()) continue;
    out += (out.empty() ? "" : "; ") + std::string("pid ") + pid + " (" + comm + "):";
    for (const auto& [prio, n] : threads) out += " " + std::to_string(n) + " at " + prio;
  }
  return out;
}

// Holds of a hand while the console still streamed, from the follower's recording: a fault
// beginning at a recorded cycle after the hand's first target update, by which the follower had
// not yet applied the last master state it received (a target's source sequence number). The
// hold after the last master state is the stale window doing its job once the console has
// stopped (every session ends with it) and is no stall. The hold and the targets are both
// stamped with the follower's cycle time (the slot time of the cycle), so no clock of another
// thread enters the comparison. The first version compared the hold's cycle time with the
// arrival time of the last received sample (stamped by the DDS thread, up to a cycle after the
// slot time of the cycle that applies it), and looked only at the first hold after the hand's
// first engagement (a hold before it went unseen).
//
// A hold is proven a stall of the machine when bare reference loops one priority above the
// follower, one per CPU (app_test::MachineStallWatch), were themselves late, beside it, by as
// much as what went missing before it, both of:
//  - the follower's loop did not run (the longest gap between its recorded cycles over the 50
//    before the hold, when over 3 ms): late by that gap less 3 ms (the follower records every 2nd
//    cycle and wakes up to 1 ms after its slot), as in dds_session_test.cpp;
//  - the stream was silent (from the last master state that arrived before the hold began):
//    late, within the silence, by the silence less 8 ms (one 5-ms console period and 3 ms).
// Nothing but the machine delays a loop at that priority; a process of the session (or another
// real-time process beside it) taking the CPU from the console or the follower does not.
void find_holds(const openmaster::analysis::SessionData& d,
                const openmaster::app_test::MachineStallWatch& machine, BenchRun& out) {
  constexpr auto kFault = static_cast<uint8_t>(openmaster::link::AdapterState::kFault);
  for (const auto& h : d.hands) {
    const auto& st = h.follower.adapter_state;
    const auto& t = h.follower.tip_F.t_ns;
    const auto& tg = h.target.t_ns;
    const auto& rx = h.received.received_ns;
    ASSERT_FALSE(tg.empty()) << h.side << ": no target update recorded";
    ASSERT_FALSE(rx.empty()) << h.side << ": no master state received";
    ASSERT_EQ(st.size(), t.size()) << h.side;
    const uint32_t last_seq = *std::max_element(h.received.seq.begin(), h.received.seq.end());
    for (std::size_t i = 1; i < st.size(); ++i) {
      if (st[i] != kFault || st[i - 1] == kFault) continue;  // not the start of a hold
      if (t[i] <= tg.front()) continue;                      // before the stream
      uint32_t applied = 0;  // the last master state applied by the hold's cycle
      for (std::size_t k = 0; k < tg.size() && tg[k] <= t[i]; ++k) {
        applied = std::max(applied, h.target.source_seq[k]);
      }
      if (applied >= last_seq) continue;  // after the stream: the console had stopped
      std::size_t g = i;  // the follower's longest gap between recorded cycles before the hold
      for (std::size_t k = i > 50 ? i - 50 : 1; k <= i; ++k) {
        if (t[k] - t[k - 1] > t[g] - t[g - 1]) g = k;
      }
      const double gap_ms = static_cast<double>(t[g] - t[g - 1]) * 1e-6;
      // The hold began after the last recorded cycle before it (t[i - 1]); samples that arrived
      // since may be the ones it waited for.
      const auto before = std::upper_bound(rx.begin(), rx.end(), t[i - 1]);
      const int64_t last_rx = before == rx.begin() ? t[i - 1] : *(before - 1);
      const double silence_ms = static_cast<double>(t[i] - last_rx) * 1e-6;
      // The console's longest publication gap up to the hold (did it stop publishing, or did
      // its samples not arrive?).
      double publish_gap_ms = 0.0;
      const auto& pub = h.master.publish_ns;
      for (std::size_t k = 1; k < pub.size(); ++k) {
        if (pub[k] > last_rx - 30'000'000 && pub[k - 1] < t[i]) {
          publish_gap_ms =
              std::max(publish_gap_ms, static_cast<double>(pub[k] - pub[k - 1]) * 1e-6);
        }
      }
      const auto w_silence = machine.worst_in(last_rx, t[i]);
      const double late_silence_ms = static_cast<double>(w_silence.late_ns) * 1e-6;
      Hold hold;
      hold.machine_stalled = late_silence_ms >= silence_ms - 8.0;
      std::ostringstream o;
      o << h.side << " held at t=" << static_cast<double>(t[i] - t.front()) * 1e-9
        << " s while the console streamed (master state " << applied << " applied by then, "
        << last_seq << " the last received): the stream was silent for " << silence_ms
        << " ms (the console's longest publication gap around it " << publish_gap_ms
        << " ms), a reference loop was late by up to " << late_silence_ms << " ms within it (cpu "
        << w_silence.cpu << ")";
      if (gap_ms > 3.0) {
        const auto w = machine.worst_in(t[g - 1], t[i] + 30'000'000);
        const double late_ms = static_cast<double>(w.late_ns) * 1e-6;
        hold.machine_stalled = hold.machine_stalled && late_ms >= gap_ms - 3.0;
        o << "; the follower's loop did not run for " << gap_ms
          << " ms, a reference loop was late by up to " << late_ms << " ms around it (cpu " << w.cpu
          << ")";
      }
      o << " — " << (hold.machine_stalled ? "the machine stalled" : "the machine did not stall");
      hold.text = o.str();
      out.holds.push_back(std::move(hold));
    }
  }
}

void published_tracking(const openmaster::analysis::SessionData& d, BenchRun& out) {
  for (const auto& h : d.hands) {
    ASSERT_EQ(h.master.publish_ns.size(), h.master.size()) << h.side;
    std::map<uint32_t, int64_t> published;
    for (std::size_t i = 0; i < h.master.size(); ++i) {
      published[h.master.seq[i]] = h.master.publish_ns[i];
    }
    openmaster::analysis::Trajectory commanded;
    std::vector<double> dead;
    const auto& tg = h.target;
    for (std::size_t i = 0; i < tg.t_ns.size(); ++i) {
      const auto p = published.find(tg.source_seq[i]);
      if (p == published.end()) continue;
      dead.push_back(static_cast<double>(tg.t_ns[i] - p->second) * 1e-9);
      if (tg.hold[i] != 0) continue;
      if (!commanded.t_ns.empty() && p->second <= commanded.t_ns.back()) continue;
      commanded.push(p->second, tg.tip_F.p_m[i]);
    }
    HandFigures f;
    f.published = openmaster::analysis::analyze_tracking(commanded, h.follower.tip_F);
    f.dead_time = openmaster::analysis::error_stats(dead);
    f.received = h.received.size();
    out.hands[h.side] = f;
  }
}

class NetnsSession : public NetnsLink {
 protected:
  // One follower + console bench session (files under dir_/<tag>) with the machine's reference
  // loops beside it; fatal failures for a process that does not start, exit cleanly or analyse.
  void run_bench(const std::string& tag, const End& follower_end, const End& console_end,
                 BenchRun& out) const {
    const std::string rt_c = std::to_string(kConsoleRt), rt_f = std::to_string(kFollowerRt);
    openmaster::app_test::MachineStallWatch machine(kFollowerRt + 1);
    const fs::path fdir = dir_ / ("follower_" + tag);
    const auto follower = start(follower_end,
                                {"follower", "--out", fdir.string(), "--duration", "0", "--domain",
                                 domain_, "--namespace", ns_ + tag, "--rt-priority", rt_f},
                                dir_ / ("follower_" + tag + ".log"));
    ASSERT_FALSE(follower->wait_line("follower: 1 kHz", 60.0).empty()) << follower->log();
    const auto before = openmaster::app_test::thread_sched(follower->pid(), follower->pid());
    const auto console =
        start(console_end,
              {"console",       "--devices", "sim",      "--scenario",  "bench",       "--duration",
               kDuration,       "--seed",    kSeed,      "--transport", "dds",         "--realtime",
               "--dds-wait",    "60",        "--domain", domain_,       "--namespace", ns_ + tag,
               "--rt-priority", rt_c},
              dir_ / ("console_" + tag + ".log"));
    const std::string others_start = other_realtime_threads({follower->pid(), console->pid()});
    ASSERT_EQ(console->wait_exit(120.0), 0) << console->log() << follower->log();
    const auto after = openmaster::app_test::thread_sched(follower->pid(), follower->pid());
    const std::string others_end = other_realtime_threads({follower->pid()});
    if (!others_start.empty() || !others_end.empty()) {
      out.others = "real-time threads of other processes beside the session: at its start [" +
                   others_start + "], at its end [" + others_end + "]";
      std::printf("%s: %s\n", tag.c_str(), out.others.c_str());
    }
    machine.stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    follower->signal(SIGTERM);
    ASSERT_EQ(follower->wait_exit(30.0), 0) << follower->log();
    ASSERT_TRUE(before.ok && after.ok) << "cannot read /proc/" << follower->pid() << "/task";
    EXPECT_EQ(after.policy, 1) << tag << ": the follower's loop is not on SCHED_FIFO\n"
                               << follower->log();
    out.major_faults = after.majflt - before.majflt;
    double worst_ms = 0.0;
    for (const auto& l : machine.late()) {
      worst_ms = std::max(worst_ms, static_cast<double>(l.late_ns) * 1e-6);
    }
    std::printf(
        "%s: follower loop thread over the session: %s; machine: %zu wake-ups later than 2 ms "
        "of %d reference loops (%d at SCHED_FIFO %d), worst %.2f ms\n",
        tag.c_str(), openmaster::app_test::sched_delta(before, after).c_str(),
        machine.late().size(), machine.loops(), machine.realtime_loops(), kFollowerRt + 1,
        worst_ms);
    out.console_log = console->log();
    EXPECT_NE(out.console_log.find("dds    write failures 0"), std::string::npos)
        << out.console_log;
    const fs::path mcap = fdir / "session.mcap";
    const fs::path an = dir_ / ("analysis_" + tag);
    const Result a = run(std::string(OPENMASTER_EXE) + " analyze '" + mcap.string() + "' --out '" +
                         an.string() + "' --quiet");
    ASSERT_EQ(a.exit_code, 0) << a.output;
    out.analysis = load(an / "summary.json");
    const openmaster::analysis::SessionData d = openmaster::analysis::read_session(mcap);
    ASSERT_EQ(d.hands.size(), 2u);
    find_holds(d, machine, out);
    published_tracking(d, out);
  }
  // run_bench, and again only when the run held a hand while the console streamed, every such
  // hold is proven a stall of the machine and the follower's loop took no major page fault
  // (docs/testing.md, "No retry that excuses a defect"): up to three runs, as for
  // ConsoleHardware.SixtySeconds… (this VM stalls now and then whatever the load: 1 of 6
  // sessions in three Release runs of this test at load 0.9, 3 of 8 in two sanitized runs, with
  // stalls of 18-100 ms of the reference loops). A hold that is not proven fails the test at
  // once, and so does a hold in the third run. The run that counts is returned in `out`.
  void run_bench_checked(const std::string& tag, const End& follower_end, const End& console_end,
                         BenchRun& out) const {
    constexpr int kRuns = 3;
    for (int r = 1; r <= kRuns; ++r) {
      const std::string run_tag = r == 1 ? tag : tag + "_run" + std::to_string(r);
      out = BenchRun{};
      run_bench(run_tag, follower_end, console_end, out);
      if (::testing::Test::HasFatalFailure() || out.holds.empty()) return;
      bool machine = out.major_faults == 0;
      for (const Hold& h : out.holds) machine = machine && h.machine_stalled;
      if (!machine || r == kRuns) {
        for (const Hold& h : out.holds) {
          ADD_FAILURE() << run_tag << (machine ? " (the last run; every run held a hand)" : "")
                        << ": " << h.text << "\n"
                        << out.others;
        }
        if (out.major_faults != 0) {
          ADD_FAILURE() << run_tag << ": the follower's loop thread took " << out.major_faults
                        << " major page faults over the session";
        }
        return;
      }
      for (const Hold& h : out.holds) {
        std::printf("%s: a machine stall held a hand (running the session once more): %s\n",
                    run_tag.c_str(), h.text.c_str());
      }
    }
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
  // The console said where its DDS traffic went.
  EXPECT_NE(ns_run.console_log.find("interface " + pair_->if_b), std::string::npos)
      << ns_run.console_log;
  EXPECT_NE(lo_run.console_log.find("interface lo"), std::string::npos) << lo_run.console_log;

  for (const char* side : {"right", "left"}) {
    const auto& la = lo_run.analysis[side];
    const auto& na = ns_run.analysis[side];
    const HandFigures& l = lo_run.hands.at(side);
    const HandFigures& n = ns_run.hands.at(side);
    std::printf(
        "%s, loopback / two namespaces:\n"
        "  tracking of the published motion: delay %.2f / %.2f ms, tip error raw mean %.4f / "
        "%.4f mm, aligned mean %.4f / %.4f mm (%zu / %zu samples)\n"
        "  analyze (target -> tip): delay %.2f / %.2f ms, raw mean %.4f / %.4f mm, aligned mean "
        "%.4f / %.4f mm; RCM p99 %.3f / %.3f mm\n"
        "  link: master states received %zu / %zu, lost %d / %d, dead time (publication -> "
        "target) median %.3f / %.3f ms, p95 %.3f / %.3f ms, max %.3f / %.3f ms\n",
        side, l.published.delay_s * 1e3, n.published.delay_s * 1e3, l.published.raw.mean * 1e3,
        n.published.raw.mean * 1e3, l.published.aligned.mean * 1e3, n.published.aligned.mean * 1e3,
        l.published.aligned.count, n.published.aligned.count, la["delay_ms"].get<double>(),
        na["delay_ms"].get<double>(), la["tip_error_mm"]["raw_mean"].get<double>(),
        na["tip_error_mm"]["raw_mean"].get<double>(),
        la["tip_error_mm"]["aligned_mean"].get<double>(),
        na["tip_error_mm"]["aligned_mean"].get<double>(),
        la["rcm_deviation_mm"]["p99"].get<double>(), na["rcm_deviation_mm"]["p99"].get<double>(),
        l.received, n.received, la["timing"]["master_state"]["lost"].get<int>(),
        na["timing"]["master_state"]["lost"].get<int>(), l.dead_time.median * 1e3,
        n.dead_time.median * 1e3, l.dead_time.p95 * 1e3, n.dead_time.p95 * 1e3,
        l.dead_time.max * 1e3, n.dead_time.max * 1e3);
    // Every master state of the 10-s stream (200 Hz) reached the follower on both links.
    EXPECT_EQ(l.received, 2000u) << side << " (loopback)";
    EXPECT_EQ(n.received, 2000u) << side << " (two namespaces)";
    EXPECT_EQ(la["timing"]["master_state"]["lost"], 0) << side << " (loopback)";
    EXPECT_EQ(na["timing"]["master_state"]["lost"], 0) << side << " (two namespaces)";
    // Both sessions tracked the same stretch of motion: the samples that count (commanded speed
    // over 2 mm/s) within 2 % (measured: 0.7 % between any two of 28 hold-free sessions). A hand
    // held while streaming stays held until the operator re-engages, and the rest of its motion
    // drops out: 20 %, 43 % and 77 % fewer samples in the three sessions where that was seen. This
    // catches such a hold wherever it came, also one the hold detection above would not see.
    EXPECT_LE(std::abs(static_cast<double>(n.published.aligned.count) -
                       static_cast<double>(l.published.aligned.count)),
              0.02 * static_cast<double>(l.published.aligned.count))
        << side << " tracked samples: two namespaces " << n.published.aligned.count << ", loopback "
        << l.published.aligned.count;
    // Tracking of the published motion: the same motion (the console's stream is byte-identical
    // for one seed) through the same controllers; only the link differs. The bound is the
    // issue's 10 %: 10 % of the ~217 ms delay is ~22 ms, about four console periods of latency a
    // two-host link would add, and the raw error grows with the delay at the same rate.
    // Measured: between any two of 28 hold-free sessions (18 Release, 10 ASan+UBSan; loopback
    // and two namespaces alike; 2 cores with two compile jobs beside them), per hand, delay
    // 1.9 %, raw mean 0.7 %, aligned mean 1.7 % at most (delay 212.7-218.8 ms, raw mean
    // 1.909-1.920 mm left and 2.013-2.027 mm right, aligned mean 0.353-0.360 mm): the bound is
    // 5x the largest. A hold while streaming moved the tip-error figures by 7-16 % (the first
    // version of this test saw 12-19 %); such a session never reaches this comparison.
    const auto within = [&](const char* what, double got, double want) {
      EXPECT_LE(std::abs(got - want), 0.10 * want)
          << side << " " << what << ": two namespaces " << got << ", loopback " << want;
    };
    within("delay, ms", n.published.delay_s * 1e3, l.published.delay_s * 1e3);
    within("tip error raw mean, mm", n.published.raw.mean * 1e3, l.published.raw.mean * 1e3);
    within("tip error aligned mean, mm", n.published.aligned.mean * 1e3,
           l.published.aligned.mean * 1e3);
  }
  std::printf("both sessions: %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

}  // namespace
