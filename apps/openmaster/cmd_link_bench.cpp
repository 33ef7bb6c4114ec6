// `openmaster link-bench`: the paper's communication test over the DDS link, in two processes on
// this machine (loopback by default; the command starts itself again as the echo peer).
//
// ping (this process)                               echo (child: link-bench --role echo)
//   MasterState, 96 B, --rate Hz, --duration s  -->  rt/<ns>/<side>/master_state
//     stamp_ns = CLOCK_MONOTONIC at publication        event: EndpointAdapter::on_master_state()
//                                                       right in the receive callback → dead time
//                                                       scheduled: a 200 Hz loop takes the newest
//                                                       sample and updates a second adapter
//   rt/<ns>_echo/<side>/master_state  <------------    the same sample, republished unchanged
//   RTT = receive time − stamp_ns; loss, duplicates, reordering from seq.
// Dead time = target update time − stamp_ns (same machine, same CLOCK_MONOTONIC). The target
// update is the real patient-side code: follower::EndpointAdapter (Eq. 4, validity checks).
// --inject SPEC puts link::FaultStage (loss, bursts, delay/jitter, duplication, reordering,
// corruption, stop/restart, clock steps; link/fault_stage.hpp) between the ping's encoder and its
// DDS writer: the wire bytes the stage lets through are published as they are
// (MasterStatePublisher::publish_wire), so the echo's subscriber and adapters meet the faults on
// the real reception path (malformed samples dropped with a reason and counted; the adapters
// hold). Size-changing corruptions cannot travel as the fixed-size DDS type and are counted as
// not sent.
// Then, if /usr/bin/ddsperf exists, `ddsperf pong` + `ddsperf ping <rate>Hz size <payload>` run
// in the same invocation under the same configuration (pong with the echo's), as the reference
// RTT.
// By default both ends stay on loopback (link::DdsConfig's defaults). Over a real link:
// --config FILE takes the `dds` section of a YAML file (network_interface, peers, multicast,
// security; config/dds.yaml), --echo-config FILE the echo peer's (default: the same), and
// --echo-netns NAME starts the echo peer and ddsperf's pong in network namespace NAME
// (/run/netns/NAME, `ip netns add`), so that one invocation measures across a veth pair
// (scripts/netns-link, docs/deployment.md).
// ddsperf's ping reports (t_now − t_sent) / 2 per pong, i.e. half the round trip; the bench
// doubles its figures so that the comparison is round trip against round trip.

#include <fcntl.h>
#include <fmt/core.h>
#include <fmt/os.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/rate_loop.hpp"
#include "core/realtime.hpp"
#include "core/spsc_ring.hpp"
#include "follower/endpoint_adapter.hpp"
#include "follower/follower_config.hpp"
#include "link/codec.hpp"
#include "link/dds_transport.hpp"
#include "link/fault_stage.hpp"
#include "openmaster/command.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_link_bench {
namespace {

using openmaster::core::SteadyClock;
using openmaster::link::MasterState;
using openmaster::link::Side;
namespace link = openmaster::link;

struct Options {
  std::string role = "ping";  // ping (default, spawns the echo) or echo
  double rate_hz = 200.0;
  double duration_s = 30.0;
  int payload_bytes = 96;
  std::string side = "right";
  int domain_id = -1;
  std::string topic_namespace;  // default openmaster_bench_<pid>
  int history_depth = 10;
  std::string json_path;    // "-" for stdout
  std::string report_path;  // echo → ping results
  bool ddsperf = true;
  double ddsperf_duration_s = 10.0;
  double scheduled_rate_hz = 200.0;
  // Two loops on one machine share CLOCK_MONOTONIC, so at equal rates their phase is frozen and
  // the scheduled dead time would be one arbitrary constant. Between two machines the clocks
  // drift and the phase sweeps; this detuning sweeps it here (1000 ppm: a full 5 ms sweep every
  // 5 s, six sweeps in the paper's 30 s).
  double scheduled_detune_ppm = 1000.0;
  std::string inject;       // FaultStage spec ("" or "none": no faults)
  int rt_priority = 0;      // SCHED_FIFO priority of the DDS threads and the scheduled receiver
  std::string config_path;  // --config: the `dds` section of this process's participants
  std::string echo_config_path;  // --echo-config: the echo peer's (default: config_path)
  std::string echo_netns;        // --echo-netns: network namespace of the echo peer and pong
  link::DdsConfig dds;           // from config_path (defaults: loopback only)
};

// What --config FILE may set: the `dds` section (as in `console`/`follower` --config).
struct LinkBenchConfig {
  link::DdsConfig dds;
  template <class V>
  void visit(V& v) {
    v("dds", dds);
  }
};

struct Percentiles {
  double mean = 0, p50 = 0, p95 = 0, p99 = 0, max = 0;
  std::size_t count = 0;
};

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.count = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const auto idx = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    return v[std::min(idx, v.size() - 1)];
  };
  double sum = 0;
  for (const double x : v) sum += x;
  p.mean = sum / static_cast<double>(v.size());
  p.p50 = at(0.50);
  p.p95 = at(0.95);
  p.p99 = at(0.99);
  p.max = v.back();
  return p;
}

int64_t samples_for(const Options& o) {
  return static_cast<int64_t>(std::llround(o.rate_hz * o.duration_s)) + 1;  // both ends included
}

// The motion the ping streams: released for the first 0.1 s, then engaged, the tool point
// circling 2 cm around the origin of W at 0.5 Hz, the handle twisting ±0.3 rad, grasp cycling.
MasterState bench_sample(uint32_t seq, double rate_hz, Side side) {
  MasterState s;
  const double t = seq / rate_hz;
  const double w = 2.0 * M_PI * 0.5;
  s.seq = seq;
  s.side = side;
  s.clutch = t < 0.1 ? 0 : 1;
  s.flags = link::master_flags::kAll;
  s.position_W_m = {0.02 * std::cos(w * t) - 0.02, 0.02 * std::sin(w * t), 0.0};
  const double a = 0.3 * std::sin(w * t);
  s.orientation_W_xyzw = {0.0, 0.0, std::sin(a / 2), std::cos(a / 2)};
  s.wrist_rad = {0.1, -0.1};
  s.grasp = 0.5 + 0.4 * std::sin(w * t);
  return s;
}

openmaster::follower::EndpointAdapter make_adapter(Side side, int64_t now) {
  const openmaster::follower::ArmConfig arm{};
  openmaster::follower::EndpointAdapter a(side, openmaster::follower::AdapterConfig{}, arm);
  a.enable(now);
  // Instrument 0.15 m through the default trocar.
  const openmaster::core::Vec3 tip(arm.trocar_F_m[0], arm.trocar_F_m[1], arm.trocar_F_m[2] - 0.15);
  a.set_measured(tip, 0.0);
  return a;
}

// The file's `dds` section with the bench's own settings over it (--domain only when given).
link::DdsConfig dds_config(const Options& o, const std::string& ns) {
  link::DdsConfig c = o.dds;
  if (o.domain_id != -1) c.domain_id = o.domain_id;
  c.topic_namespace = ns;
  c.history_depth = o.history_depth;
  c.realtime_priority = o.rt_priority;
  return c;
}

Side parse_side(const std::string& s) {
  if (s == "right") return Side::kRight;
  if (s == "left") return Side::kLeft;
  throw std::invalid_argument("--side: expected right or left, got '" + s + "'");
}

// 1-, 5- and 15-minute load averages of this machine (/proc/loadavg), "?" if unreadable.
std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  if (!(f >> a >> b >> c)) return "?";
  return a + " " + b + " " + c;
}

// ---------------------------------------------------------------------------------------------
// Echo role

struct EchoResults {
  int64_t received = 0;  // unique seqs received
  int64_t duplicates = 0;
  int64_t reordered = 0;
  int64_t dropped = 0;  // malformed (subscriber drops)
  std::vector<double> dead_event_us;
  std::vector<double> dead_scheduled_us;
  int64_t superseded = 0;  // samples the scheduled loop never used (a newer one was waiting)
  int64_t event_accepted = 0, event_faults = 0, sched_accepted = 0, sched_faults = 0;
};

int run_echo(const Options& o) {
  const Side side = parse_side(o.side);
  const int64_t n = samples_for(o);
  SteadyClock clock;
  link::DdsParticipant in(dds_config(o, o.topic_namespace));
  link::DdsParticipant out(dds_config(o, o.topic_namespace + "_echo"));
  link::MasterStatePublisher echo(out, side);

  EchoResults r;
  r.dead_event_us.reserve(static_cast<std::size_t>(n));
  r.dead_scheduled_us.reserve(static_cast<std::size_t>(n));
  std::vector<uint8_t> seen(static_cast<std::size_t>(n), 0);
  auto event_adapter = make_adapter(side, clock.now_ns());
  auto sched_adapter = make_adapter(side, clock.now_ns());
  openmaster::core::SpscRing<MasterState, 64> mailbox;
  std::atomic<int64_t> last_rx_ns{0};
  std::atomic<int64_t> unique{0};
  int64_t last_seq = -1;

  std::array<std::atomic<uint64_t>, link::kDropReasonCount> drops_by_reason{};
  auto sub = std::make_unique<link::MasterStateSubscriber>(
      in, side,
      [&](const MasterState& s, const link::ReceiveInfo& info) {
        // Event-driven target update, in the receive callback.
        const auto ev = event_adapter.on_master_state(s, info.receive_ns);
        const int64_t t_update = clock.now_ns();
        if (ev == openmaster::follower::AdapterEvent::kFaulted) ++r.event_faults;
        if (event_adapter.target().source_seq == s.seq) ++r.event_accepted;
        (void)mailbox.try_push(s);
        (void)echo.publish(s);
        if (s.seq < seen.size()) {
          if (seen[s.seq]++ == 0) {
            r.dead_event_us.push_back(static_cast<double>(t_update - s.stamp_ns) * 1e-3);
            unique.fetch_add(1, std::memory_order_relaxed);
          } else {
            ++r.duplicates;
          }
        }
        if (static_cast<int64_t>(s.seq) < last_seq) ++r.reordered;
        last_seq = std::max<int64_t>(last_seq, s.seq);
        last_rx_ns.store(info.receive_ns, std::memory_order_relaxed);
      },
      [&](const link::SampleDrop& d) {
        // Malformed: counted by reason; the event-driven adapter holds (decode error).
        drops_by_reason[static_cast<std::size_t>(d.reason)].fetch_add(1);
        if (event_adapter.on_decode_error(d.receive_ns) ==
            openmaster::follower::AdapterEvent::kFaulted) {
          ++r.event_faults;
        }
      });

  // 200 Hz scheduled receiver: the paper's robot-side node.
  std::atomic<bool> stop{false};
  std::thread scheduled([&] {
    if (o.rt_priority > 0) {
      openmaster::core::set_realtime_priority("link-bench echo (scheduled loop)", o.rt_priority);
    }
    openmaster::core::RateLoop loop(
        clock,
        static_cast<int64_t>(1e9 / o.scheduled_rate_hz * (1.0 + 1e-6 * o.scheduled_detune_ppm)));
    loop.start();
    int64_t last_used = -1;
    while (!stop.load(std::memory_order_relaxed)) {
      loop.wait_next();
      MasterState s;
      MasterState newest;
      bool have = false;
      while (mailbox.try_pop(s)) {
        if (have) ++r.superseded;
        newest = s;
        have = true;
      }
      if (!have || static_cast<int64_t>(newest.seq) <= last_used) continue;
      const auto ev = sched_adapter.on_master_state(newest, clock.now_ns());
      const int64_t t_update = clock.now_ns();
      if (ev == openmaster::follower::AdapterEvent::kFaulted) ++r.sched_faults;
      if (sched_adapter.target().source_seq == newest.seq) ++r.sched_accepted;
      r.dead_scheduled_us.push_back(static_cast<double>(t_update - newest.stamp_ns) * 1e-3);
      last_used = newest.seq;
    }
  });

  // Runs until every sample arrived, 2 s after the stream went quiet, or a hard timeout.
  const int64_t t0 = clock.now_ns();
  const int64_t hard = t0 + static_cast<int64_t>((o.duration_s + 40.0) * 1e9);
  while (true) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const int64_t now = clock.now_ns();
    const int64_t last = last_rx_ns.load(std::memory_order_relaxed);
    if (unique.load() >= n) break;
    if (last != 0 && now - last > 2'000'000'000) break;
    if (now > hard) break;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // let the 200 Hz loop take the last
  stop = true;
  scheduled.join();
  const auto stats = sub->stats();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // echo of the last samples
  sub.reset();  // no callback runs after this: the results below are ours alone
  r.received = unique.load();
  r.dropped = static_cast<int64_t>(stats.dropped);

  std::ofstream f(o.report_path);
  if (!f) throw std::runtime_error("link-bench echo: cannot write " + o.report_path);
  const auto de = percentiles(r.dead_event_us);
  const auto ds = percentiles(r.dead_scheduled_us);
  f << "received " << r.received << "\nduplicates " << r.duplicates << "\nreordered " << r.reordered
    << "\ndropped " << r.dropped << "\nsuperseded " << r.superseded << "\nevent_accepted "
    << r.event_accepted << "\nevent_faults " << r.event_faults << "\nsched_accepted "
    << r.sched_accepted << "\nsched_faults " << r.sched_faults << "\nevent_count " << de.count
    << "\nevent_mean " << de.mean << "\nevent_p50 " << de.p50 << "\nevent_p99 " << de.p99
    << "\nevent_max " << de.max << "\nsched_count " << ds.count << "\nsched_mean " << ds.mean
    << "\nsched_p50 " << ds.p50 << "\nsched_p99 " << ds.p99 << "\nsched_max " << ds.max << "\n";
  for (std::size_t i = 0; i < link::kDropReasonCount; ++i) {
    f << "drop_" << i << " " << drops_by_reason[i].load() << "\n";
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// ddsperf reference

struct DdsperfResult {
  bool ran = false;
  std::string note;
  double p50_us = 0, p99_us = 0, mean_us = 0;
  int64_t count = 0;
};

// /run/netns/NAME (made by `ip netns add NAME`), checked before anything is started.
std::string netns_path(const std::string& name) {
  const std::string path = "/run/netns/" + name;
  if (access(path.c_str(), R_OK) != 0) {
    throw std::invalid_argument("link-bench --echo-netns: no network namespace '" + name + "' (" +
                                path + " not readable; create it with `ip netns add`)");
  }
  return path;
}

// Starts `args` with CYCLONEDDS_URI = uri, in network namespace `netns` unless "" (then the
// child enters it before exec; exit code 126 and a message on stderr when it cannot).
pid_t spawn(const std::vector<std::string>& args, const std::string& uri, const char* out_path,
            const std::string& netns = "") {
  const std::string ns_path = netns.empty() ? std::string() : netns_path(netns);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("link-bench: fork failed");
  if (pid == 0) {
    if (!ns_path.empty()) {
      const int fd = open(ns_path.c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0 || setns(fd, CLONE_NEWNET) != 0) {
        constexpr char kMsg[] = "link-bench: cannot enter the echo's network namespace\n";
        (void)!write(STDERR_FILENO, kMsg, sizeof(kMsg) - 1);
        _exit(126);
      }
      close(fd);
    }
    setenv("CYCLONEDDS_URI", uri.c_str(), 1);
    if (out_path != nullptr) {
      if (std::freopen(out_path, "w", stdout) == nullptr) _exit(127);
      if (std::freopen("/dev/null", "w", stderr) == nullptr) _exit(127);
    }
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

bool wait_child(pid_t pid, double timeout_s, int& status) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return false;
}

// pong with the echo's configuration (and in its namespace), ping with this process's.
DdsperfResult run_ddsperf(const Options& o, const link::DdsConfig& cfg,
                          const link::DdsConfig& echo_cfg, int domain) {
  DdsperfResult r;
  const char* exe = "/usr/bin/ddsperf";
  if (access(exe, X_OK) != 0) {
    r.note = "ddsperf not installed";
    return r;
  }
  const std::string uri = link::dds_config_xml(cfg);
  const std::string echo_uri = link::dds_config_xml(echo_cfg);
  const int secs = std::max(2, static_cast<int>(std::lround(o.ddsperf_duration_s)));
  const std::string dom = std::to_string(domain);
  const std::string out = "/tmp/openmaster-link-bench-ddsperf-" + std::to_string(getpid()) + ".txt";
  const pid_t pong = spawn({exe, "-i", dom, "-D", std::to_string(secs + 3), "pong"}, echo_uri,
                           "/dev/null", o.echo_netns);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::string rate = fmt::format("{}Hz", static_cast<int>(std::lround(o.rate_hz)));
  const pid_t ping = spawn({exe, "-i", dom, "-D", std::to_string(secs), "ping", rate, "size",
                            std::to_string(o.payload_bytes)},
                           uri, out.c_str());
  int st = 0;
  wait_child(ping, secs + 10, st);
  wait_child(pong, 5, st);
  // Lines: "... size 96 mean 16.9us min 12.3us 50% 13.4us 90% 16.2us 99% 92.6us max ... cnt 199"
  std::ifstream f(out);
  std::string line;
  std::vector<double> p50s;
  std::vector<double> p99s;
  double weighted_mean = 0;
  while (std::getline(f, line)) {
    if (line.find(" mean ") == std::string::npos || line.find(" cnt ") == std::string::npos)
      continue;
    std::istringstream is(line);
    std::string tok;
    std::map<std::string, std::string> kv;
    std::string prev;
    while (is >> tok) {
      kv[prev] = tok;
      prev = tok;
    }
    auto us = [&](const char* k) { return std::strtod(kv[k].c_str(), nullptr); };
    const int64_t cnt = std::strtoll(kv["cnt"].c_str(), nullptr, 10);
    if (cnt <= 0) continue;
    p50s.push_back(us("50%"));
    p99s.push_back(us("99%"));
    weighted_mean += us("mean") * static_cast<double>(cnt);
    r.count += cnt;
  }
  std::remove(out.c_str());
  if (r.count == 0) {
    r.note = "ddsperf produced no round trips";
    return r;
  }
  r.ran = true;
  // ddsperf's ping statistics are half the round trip: it records (t_now − t_sent) / 2 per pong
  // (a one-way estimate). Doubled here, so that both rows are round trips.
  r.p50_us = 2.0 * percentiles(p50s).p50;  // median of the per-second medians
  r.p99_us = 2.0 * percentiles(p99s).p50;  // median of the per-second p99s
  r.mean_us = 2.0 * weighted_mean / static_cast<double>(r.count);
  r.note = fmt::format(
      "ddsperf ping {} size {} / pong, {} s; per-second medians; ddsperf prints half the round "
      "trip, doubled here",
      rate, o.payload_bytes, secs);
  return r;
}

// ---------------------------------------------------------------------------------------------
// Ping role

std::map<std::string, double> read_report(const std::string& path) {
  std::map<std::string, double> m;
  std::ifstream f(path);
  std::string k;
  double v = 0;
  while (f >> k >> v) m[k] = v;
  return m;
}

// What one ping run measured, for printing and --json.
struct PingRun {
  int64_t sent = 0, write_failures = 0, unsendable = 0, wire_sent = 0;
  int64_t dup = 0, reordered = 0, echoed = 0;
  int domain = 0;
  const link::FaultStage* stage = nullptr;
  openmaster::core::RateLoopStats loop_stats;
  std::vector<double> rtt_us;
  std::map<std::string, double> rep;  // the echo peer's report
  DdsperfResult perf;
  std::string load_before;
  std::string route_ping, route_echo;  // route(): interface -> peers of either end
};

// --json: the run's figures as one JSON object (to a file, or stdout for "-").
void write_ping_json(const Options& oo, const PingRun& p, const Percentiles& rtt, int64_t lost,
                     int64_t delivered, const std::string& load_after) {
  const link::FaultStage* stage = p.stage;
  const auto get = [&](const char* k) {
    const auto it = p.rep.find(k);
    return it == p.rep.end() ? 0.0 : it->second;
  };
  const int64_t sent = p.sent, dup = p.dup, reordered = p.reordered, echoed = p.echoed;
  const int64_t write_failures = p.write_failures, unsendable = p.unsendable;
  const int64_t wire_sent = p.wire_sent;
  const int domain = p.domain;
  const std::string& load_before = p.load_before;
  const DdsperfResult& perf = p.perf;
  std::string j = "{\n";
  j += fmt::format(
      "  \"rate_hz\": {}, \"duration_s\": {}, \"payload_bytes\": {}, \"domain\": {},\n"
      "  \"sent\": {}, \"delivered\": {}, \"lost\": {}, \"duplicated\": {}, \"reordered\": {},\n"
      "  \"round_trips\": {}, \"write_failures\": {}, \"malformed\": {},\n"
      "  \"load_average\": {{\"before\": \"{}\", \"after\": \"{}\"}}, \"cpus\": {}, "
      "\"rt_priority\": {},\n"
      "  \"route\": {{\"ping\": \"{}\", \"echo\": \"{}\", \"echo_netns\": \"{}\"}},\n",
      oo.rate_hz, oo.duration_s, oo.payload_bytes, domain, sent, delivered, lost,
      static_cast<int64_t>(get("duplicates")) + dup,
      static_cast<int64_t>(get("reordered")) + reordered, echoed, write_failures,
      static_cast<int64_t>(get("dropped")), load_before, load_after,
      std::thread::hardware_concurrency(), oo.rt_priority, p.route_ping, p.route_echo,
      oo.echo_netns);
  j += "  \"malformed_by_reason\": {";
  for (std::size_t i = 0, k = 0; i < link::kDropReasonCount; ++i) {
    const auto c = static_cast<int64_t>(get(fmt::format("drop_{}", i).c_str()));
    if (c == 0) continue;
    j += fmt::format("{}\"{}\": {}", k++ == 0 ? "" : ", ",
                     link::drop_reason_name(static_cast<link::DropReason>(i)), c);
  }
  j += "},\n";
  if (stage) {
    const link::FaultStats& fs = stage->stats();
    j += fmt::format(
        "  \"inject\": {{\"spec\": \"{}\", \"pushed\": {}, \"lost\": {}, \"duplicated\": {}, "
        "\"reordered\": {}, \"corrupted\": {}, \"unsendable\": {}, \"restarts\": {}, "
        "\"clock_steps\": {}, \"written\": {}}},\n",
        link::to_fault_spec(stage->config()), fs.pushed, fs.lost(), fs.duplicated, fs.reordered,
        fs.corrupted(), unsendable, fs.restarts, fs.clock_steps, wire_sent);
  }
  j += fmt::format(
      "  \"rtt_us\": {{\"mean\": {:.3f}, \"p50\": {:.3f}, \"p95\": {:.3f}, \"p99\": {:.3f}, "
      "\"max\": {:.3f}}},\n",
      rtt.mean, rtt.p50, rtt.p95, rtt.p99, rtt.max);
  j += fmt::format(
      "  \"dead_time_us\": {{\"event\": {{\"mean\": {:.3f}, \"p50\": {:.3f}, \"p99\": {:.3f}, "
      "\"max\": {:.3f}, \"count\": {}}}, \"scheduled\": {{\"rate_hz\": {}, \"mean\": {:.3f}, "
      "\"p50\": {:.3f}, \"p99\": {:.3f}, \"max\": {:.3f}, \"count\": {}, \"superseded\": "
      "{}}}}},\n",
      get("event_mean"), get("event_p50"), get("event_p99"), get("event_max"),
      static_cast<int64_t>(get("event_count")), oo.scheduled_rate_hz, get("sched_mean"),
      get("sched_p50"), get("sched_p99"), get("sched_max"),
      static_cast<int64_t>(get("sched_count")), static_cast<int64_t>(get("superseded")),
      oo.scheduled_detune_ppm);
  j += fmt::format(
      "  \"target_update\": {{\"code\": \"follower::EndpointAdapter::on_master_state\", "
      "\"event_accepted\": {}, \"event_faults\": {}, \"scheduled_accepted\": {}, "
      "\"scheduled_faults\": {}}},\n",
      static_cast<int64_t>(get("event_accepted")), static_cast<int64_t>(get("event_faults")),
      static_cast<int64_t>(get("sched_accepted")), static_cast<int64_t>(get("sched_faults")));
  if (perf.ran) {
    j += fmt::format(
        "  \"ddsperf_rtt_us\": {{\"p50\": {:.3f}, \"p99\": {:.3f}, \"mean\": {:.3f}, \"count\": "
        "{}}},\n  \"rtt_p50_over_ddsperf_p50\": {:.3f}\n}}\n",
        perf.p50_us, perf.p99_us, perf.mean_us, perf.count, rtt.p50 / perf.p50_us);
  } else {
    j += fmt::format("  \"ddsperf_rtt_us\": null, \"ddsperf_note\": \"{}\"\n}}\n", perf.note);
  }
  if (oo.json_path == "-") {
    fmt::print("{}", j);
  } else {
    std::ofstream f(oo.json_path);
    if (!f) throw std::runtime_error("link-bench: cannot write --json " + oo.json_path);
    f << j;
  }
}

// Prints the run's figures (and writes --json); returns the lost count.
int64_t report_ping(const Options& oo, const PingRun& p) {
  const link::FaultStage* stage = p.stage;
  const int64_t sent = p.sent, unsendable = p.unsendable;
  const int64_t wire_sent = p.wire_sent, dup = p.dup, reordered = p.reordered;
  const auto& loop_stats = p.loop_stats;
  const auto& rep = p.rep;
  const DdsperfResult& perf = p.perf;
  const std::string& load_before = p.load_before;
  const int64_t echoed = p.echoed;
  const auto rtt = percentiles(p.rtt_us);
  const auto get = [&](const char* k) {
    const auto it = rep.find(k);
    return it == rep.end() ? 0.0 : it->second;
  };
  const auto delivered = static_cast<int64_t>(get("received"));
  const int64_t lost = sent - delivered;
  int64_t malformed_total = 0;
  std::string by_reason;
  for (std::size_t i = 0; i < link::kDropReasonCount; ++i) {
    const auto c = static_cast<int64_t>(get(fmt::format("drop_{}", i).c_str()));
    malformed_total += c;
    if (c > 0) {
      by_reason += fmt::format("{}{}: {}", by_reason.empty() ? "" : ", ",
                               link::drop_reason_name(static_cast<link::DropReason>(i)), c);
    }
  }

  fmt::print("\n  {:<34} {}\n", "sent", sent);
  fmt::print("  {:<34} {} / {}\n", "delivered (ping -> echo)", delivered, sent);
  fmt::print("  {:<34} {}\n", "lost", lost);
  fmt::print("  {:<34} {} (echo side) / {} (ping side)\n", "duplicated",
             static_cast<int64_t>(get("duplicates")), dup);
  fmt::print("  {:<34} {} (echo side) / {} (ping side)\n", "reordered",
             static_cast<int64_t>(get("reordered")), reordered);
  fmt::print("  {:<34} {} / {}\n", "round trips completed", echoed, sent);
  fmt::print("  {:<34} {}{}\n", "malformed at echo (dropped)", static_cast<int64_t>(get("dropped")),
             by_reason.empty() ? "" : " (" + by_reason + ")");
  if (stage) {
    const link::FaultStats& fs = stage->stats();
    fmt::print(
        "  {:<34} {}: {} pushed, {} lost (random {}, burst {}, stopped {}), {} duplicated, {} "
        "reordered, {} corrupted ({} not sendable: size changed), {} restarts, {} clock steps, "
        "{} copies written\n",
        "injected faults", link::to_fault_spec(stage->config()), fs.pushed, fs.lost(),
        fs.lost_random, fs.lost_burst, fs.lost_stopped, fs.duplicated, fs.reordered, fs.corrupted(),
        unsendable, fs.restarts, fs.clock_steps, wire_sent);
  }
  fmt::print("  {:<34} {} overruns, jitter mean {:.1f} us, max {:.1f} us\n", "sender 200 Hz loop",
             loop_stats.overruns, loop_stats.jitter_ns.mean() * 1e-3,
             loop_stats.jitter_ns.max() * 1e-3);
  fmt::print("\n  {:<34} {:>9} {:>9} {:>9} {:>9} {:>9}\n", "", "mean", "p50", "p95", "p99", "max");
  fmt::print("  {:<34} {:>9.1f} {:>9.1f} {:>9.1f} {:>9.1f} {:>9.1f}\n", "RTT (echo), us", rtt.mean,
             rtt.p50, rtt.p95, rtt.p99, rtt.max);
  fmt::print("  {:<34} {:>9.1f} {:>9.1f} {:>9} {:>9.1f} {:>9.1f}\n", "dead time event-driven, us",
             get("event_mean"), get("event_p50"), "", get("event_p99"), get("event_max"));
  fmt::print("  {:<34} {:>9.1f} {:>9.1f} {:>9} {:>9.1f} {:>9.1f}\n",
             fmt::format("dead time {} Hz scheduled, us", oo.scheduled_rate_hz), get("sched_mean"),
             get("sched_p50"), "", get("sched_p99"), get("sched_max"));
  if (perf.ran) {
    fmt::print("  {:<34} {:>9.1f} {:>9.1f} {:>9} {:>9.1f} {:>9}\n", "ddsperf RTT, us", perf.mean_us,
               perf.p50_us, "", perf.p99_us, "");
    fmt::print("  {:<34} {:.2f}x\n", "RTT p50 / ddsperf p50", rtt.p50 / perf.p50_us);
  }
  fmt::print(
      "\n  target update: follower::EndpointAdapter::on_master_state (event: {} accepted, "
      "{} faults; scheduled: {} accepted, {} faults, {} samples superseded)\n",
      static_cast<int64_t>(get("event_accepted")), static_cast<int64_t>(get("event_faults")),
      static_cast<int64_t>(get("sched_accepted")), static_cast<int64_t>(get("sched_faults")),
      static_cast<int64_t>(get("superseded")));
  fmt::print("  ddsperf: {}\n", perf.note);
  const std::string load_after = load_average();
  fmt::print("  load average {} before, {} after\n", load_before, load_after);

  if (!oo.json_path.empty()) write_ping_json(oo, p, rtt, lost, delivered, load_after);
  (void)malformed_total;
  return lost;
}

// The echo peer: this executable again, with the ping's settings (its own --config and network
// namespace when given); it writes its figures to `report` when done.
pid_t spawn_echo(const Options& oo, const std::string& self_exe, int domain,
                 const std::string& report, const std::string& uri) {
  std::vector<std::string> args{self_exe,
                                "link-bench",
                                "--role",
                                "echo",
                                "--rate",
                                fmt::format("{}", oo.rate_hz),
                                "--duration",
                                fmt::format("{}", oo.duration_s),
                                "--side",
                                oo.side,
                                "--domain",
                                std::to_string(domain),
                                "--namespace",
                                oo.topic_namespace,
                                "--depth",
                                std::to_string(oo.history_depth),
                                "--scheduled-rate",
                                fmt::format("{}", oo.scheduled_rate_hz),
                                "--scheduled-detune-ppm",
                                fmt::format("{}", oo.scheduled_detune_ppm),
                                "--rt-priority",
                                std::to_string(oo.rt_priority),
                                "--report",
                                report};
  const std::string& config = oo.echo_config_path.empty() ? oo.config_path : oo.echo_config_path;
  if (!config.empty()) {
    args.emplace_back("--config");
    args.push_back(config);
  }
  return spawn(args, uri, nullptr, oo.echo_netns);
}

// The echo peer's `dds` section: --echo-config, else the ping's own.
link::DdsConfig echo_dds_config(const Options& oo) {
  Options e = oo;
  if (!oo.echo_config_path.empty()) {
    LinkBenchConfig c;
    openmaster::core::apply_file(c, oo.echo_config_path);
    e.dds = c.dds;
  }
  return dds_config(e, oo.topic_namespace);
}

// "lo → localhost" or "veth0 → 10.0.0.2, …": where a configuration sends its traffic.
std::string route(const link::DdsConfig& c) {
  std::string peers;
  for (const auto& p : c.peers) peers += (peers.empty() ? "" : ", ") + p;
  return fmt::format("{} -> {}", c.network_interface.empty() ? "(any)" : c.network_interface,
                     peers.empty() ? "(no peers)" : peers);
}

void check_ping_options(const Options& o) {
  if (o.payload_bytes != static_cast<int>(link::kMasterStateWireSize)) {
    throw std::invalid_argument(fmt::format(
        "--payload: the link carries MasterState, {} bytes; got {} (other sizes are not "
        "implemented on the OpenMaster path)",
        link::kMasterStateWireSize, o.payload_bytes));
  }
  if (o.rate_hz <= 0 || o.rate_hz > 10000 || o.duration_s <= 0) {
    throw std::invalid_argument("--rate must be in (0, 10000] Hz and --duration > 0 s");
  }
}

int run_ping(const Options& o, const std::string& self_exe) {
  check_ping_options(o);
  const Side side = parse_side(o.side);
  const int64_t n = samples_for(o);
  const bool inject = !o.inject.empty() && o.inject != "none";
  const link::FaultConfig inject_config =
      inject ? link::parse_fault_spec(o.inject) : link::FaultConfig{};  // bad spec: error here
  SteadyClock clock;
  Options oo = o;
  if (oo.topic_namespace.empty()) oo.topic_namespace = fmt::format("openmaster_bench_{}", getpid());
  const std::string report = fmt::format("/tmp/openmaster-link-bench-{}.txt", getpid());
  std::remove(report.c_str());

  link::DdsParticipant tx(dds_config(oo, oo.topic_namespace));
  link::DdsParticipant rx(dds_config(oo, oo.topic_namespace + "_echo"));
  const int domain = tx.domain_id();
  const std::string uri = link::dds_config_xml(dds_config(oo, oo.topic_namespace));
  const link::DdsConfig echo_cfg = echo_dds_config(oo);
  const std::string route_ping = route(dds_config(oo, oo.topic_namespace));
  const std::string route_echo = route(echo_cfg);

  // The echo peer: this executable again.
  const pid_t echo_pid = spawn_echo(oo, self_exe, domain, report, uri);

  link::MasterStatePublisher pub(tx, side);
  std::vector<uint8_t> seen(static_cast<std::size_t>(n), 0);
  std::vector<double> rtt_us;
  rtt_us.reserve(static_cast<std::size_t>(n));
  int64_t dup = 0, reordered = 0, last_seq = -1;
  std::atomic<int64_t> echoed{0};
  auto sub = std::make_unique<link::MasterStateSubscriber>(
      rx, side, [&](const MasterState& s, const link::ReceiveInfo& info) {
        if (s.seq >= seen.size()) return;
        if (seen[s.seq]++ != 0) {
          ++dup;
          return;
        }
        if (static_cast<int64_t>(s.seq) < last_seq) ++reordered;
        last_seq = std::max<int64_t>(last_seq, s.seq);
        rtt_us.push_back(static_cast<double>(info.receive_ns - s.stamp_ns) * 1e-3);
        echoed.fetch_add(1, std::memory_order_relaxed);
      });

  constexpr int64_t kMatchTimeout = 30'000'000'000;
  if (!pub.wait_for_subscribers(1, kMatchTimeout) || !sub->wait_for_publishers(1, kMatchTimeout)) {
    kill(echo_pid, SIGKILL);
    int st = 0;
    waitpid(echo_pid, &st, 0);
    throw std::runtime_error("link-bench: the echo peer did not match within 30 s");
  }
  // Discovery settles in both directions (a reader drops data of writers it does not know yet).
  std::this_thread::sleep_for(std::chrono::milliseconds(500));

  const std::string load_before = load_average();
  fmt::print(
      "link-bench: {} samples of {} B at {} Hz ({} s) on {} (domain {}; ping {}, echo {}{}), "
      "load average {}, {} CPUs{}\n",
      n, link::kMasterStateWireSize, oo.rate_hz, oo.duration_s, pub.topic(), domain, route_ping,
      route_echo, oo.echo_netns.empty() ? "" : " in network namespace " + oo.echo_netns,
      load_before, std::thread::hardware_concurrency(),
      oo.rt_priority > 0 ? fmt::format(", DDS threads SCHED_FIFO {}", oo.rt_priority) : "");
  std::fflush(stdout);
  openmaster::core::RateLoop loop(clock, static_cast<int64_t>(std::llround(1e9 / oo.rate_hz)));
  loop.start();
  int64_t sent = 0, write_failures = 0, unsendable = 0, wire_sent = 0;
  std::unique_ptr<link::FaultStage> stage;
  if (inject) stage = std::make_unique<link::FaultStage>(inject_config);
  std::array<uint8_t, link::kMasterStateWireSize> wire{};
  auto forward = [&](std::span<const uint8_t> bytes, int64_t /*publish_ns*/) {
    if (bytes.size() != link::kMasterStateWireSize) {
      ++unsendable;
    } else if (pub.publish_wire(bytes)) {
      ++wire_sent;
    } else {
      ++write_failures;
    }
  };
  for (int64_t i = 0; i < n; ++i) {
    loop.wait_next();
    MasterState s = bench_sample(static_cast<uint32_t>(i), oo.rate_hz, side);
    s.stamp_ns = clock.now_ns();
    if (stage) {
      link::encode(s, wire);
      (void)stage->push(wire, s.stamp_ns);
      (void)stage->pop(clock.now_ns(), forward);
      ++sent;
    } else if (pub.publish(s)) {
      ++sent;
    } else {
      ++write_failures;
    }
  }
  if (stage) {
    // Copies still held back by delay/jitter/reordering.
    const int64_t until = clock.now_ns() + 1'000'000'000;
    while (stage->pending() > 0 && clock.now_ns() < until) {
      loop.wait_next();
      (void)stage->pop(clock.now_ns(), forward);
    }
  }
  // Wait for the last echoes (up to 2 s), then stop receiving before reading the results.
  for (int i = 0; i < 100 && echoed.load() < sent; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  sub.reset();
  const auto loop_stats = loop.stats();

  int st = 0;
  const bool echo_done = wait_child(echo_pid, 60, st);
  const auto rep = read_report(report);
  std::remove(report.c_str());
  if (!echo_done || rep.empty())
    throw std::runtime_error("link-bench: the echo peer gave no report");

  DdsperfResult perf;
  if (oo.ddsperf) {
    perf = run_ddsperf(oo, dds_config(oo, oo.topic_namespace), echo_cfg, domain);
  } else {
    perf.note = "skipped (--no-ddsperf)";
  }

  PingRun run;
  run.sent = sent;
  run.write_failures = write_failures;
  run.unsendable = unsendable;
  run.wire_sent = wire_sent;
  run.dup = dup;
  run.reordered = reordered;
  run.echoed = echoed.load();
  run.domain = domain;
  run.stage = stage.get();
  run.loop_stats = loop_stats;
  run.rtt_us = std::move(rtt_us);
  run.rep = rep;
  run.perf = perf;
  run.load_before = load_before;
  run.route_ping = route_ping;
  run.route_echo = route_echo;
  const int64_t lost = report_ping(oo, run);
  // With injected faults, loss and malformed samples are the point: only write failures fail.
  if (stage) return write_failures == 0 ? 0 : 1;
  return lost == 0 && write_failures == 0 ? 0 : 1;
}

const openmaster::cli::Registration kRegistration{
    "link-bench",
    "Communication test over the DDS link: 96-B MasterState at 200 Hz, loss, RTT, dead time",
    [](CLI::App& sub) {
      auto o = std::make_shared<Options>();
      sub.add_option("--role", o->role, "ping (starts the echo peer itself) or echo")
          ->check(CLI::IsMember({"ping", "echo"}));
      sub.add_option("--rate", o->rate_hz, "publication rate, Hz")->capture_default_str();
      sub.add_option("--duration", o->duration_s, "duration, s")->capture_default_str();
      sub.add_option("--payload", o->payload_bytes, "payload size, bytes (MasterState: 96)")
          ->capture_default_str();
      sub.add_option("--side", o->side, "hand: right or left")->capture_default_str();
      sub.add_option("--domain", o->domain_id, "DDS domain (-1: ROS_DOMAIN_ID, else 0)")
          ->capture_default_str();
      sub.add_option("--namespace", o->topic_namespace,
                     "topic namespace (default openmaster_bench_<pid>)");
      sub.add_option("--depth", o->history_depth, "keep-last depth, samples")
          ->capture_default_str();
      sub.add_option("--scheduled-rate", o->scheduled_rate_hz, "rate of the scheduled receiver, Hz")
          ->capture_default_str();
      sub.add_option("--scheduled-detune-ppm", o->scheduled_detune_ppm,
                     "period detuning of the scheduled receiver (phase sweep), ppm")
          ->capture_default_str();
      sub.add_option("--json", o->json_path, "write results as JSON to this file ('-': stdout)");
      sub.add_option("--report", o->report_path, "(echo role) where to write its results");
      sub.add_option("--ddsperf-duration", o->ddsperf_duration_s, "ddsperf reference run, s")
          ->capture_default_str();
      sub.add_flag("!--no-ddsperf", o->ddsperf, "skip the ddsperf reference run");
      sub.add_option("--rt-priority", o->rt_priority,
                     "SCHED_FIFO priority of CycloneDDS's receive/delivery/event threads (both "
                     "processes and the ddsperf reference) and of the scheduled receiver; 0: off")
          ->capture_default_str();
      sub.add_option("--config", o->config_path,
                     "YAML whose `dds` section (network_interface, peers, …; config/dds.yaml) "
                     "this process uses; --domain/--namespace/--depth/--rt-priority override it "
                     "(default: loopback only)");
      sub.add_option("--echo-config", o->echo_config_path,
                     "(ping) the echo peer's and ddsperf pong's `dds` YAML (default: --config)");
      sub.add_option("--echo-netns", o->echo_netns,
                     "(ping) start the echo peer and ddsperf pong in this network namespace "
                     "(/run/netns/NAME, `ip netns add`; needs CAP_SYS_ADMIN)");
      sub.add_option("--inject", o->inject,
                     "fault stage spec on the ping's wire bytes, e.g. "
                     "loss=0.01,dup=0.01,corrupt=0.01,stop=10s+100ms (link/fault_stage.hpp)");
      sub.callback([o] {
        int code = 0;
        if (!o->config_path.empty()) {
          LinkBenchConfig c;
          openmaster::core::apply_file(c, o->config_path);
          o->dds = c.dds;
        }
        if (!o->echo_netns.empty()) (void)netns_path(o->echo_netns);
        if (o->role == "echo") {
          if (o->report_path.empty() || o->topic_namespace.empty()) {
            throw std::invalid_argument("--role echo needs --report and --namespace");
          }
          code = run_echo(*o);
        } else {
          std::array<char, 4096> buf{};
          const ssize_t len = readlink("/proc/self/exe", buf.data(), buf.size() - 1);
          if (len <= 0) throw std::runtime_error("link-bench: cannot resolve /proc/self/exe");
          code = run_ping(*o, std::string(buf.data(), static_cast<std::size_t>(len)));
        }
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_link_bench
