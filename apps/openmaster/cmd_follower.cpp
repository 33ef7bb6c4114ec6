// `openmaster follower`: the patient-side process — both hands' EndpointAdapter + RCM controller
// (follower::FollowerArm) on the simulated dual-FR3 platform (sim::FollowerWorld), fed only by
// MasterState samples received over DDS from `openmaster console --transport dds`, paced in real
// time at 1 kHz. Publishes each hand's FollowerState back (200 Hz) and records its side to MCAP.
//
//   openmaster follower [--out DIR] [--duration S] [--config FILE] [--domain N] [--namespace NS]
//
// Threads: CycloneDDS's receive thread runs the subscribers' handlers, which only push the
// decoded sample (or "malformed") into a per-hand lock-free ring; the 1 kHz loop drains the
// rings into the adapters, steps the arms and the platform, and pushes FollowerState into a
// ring that a publisher thread writes to DDS (the 1 kHz loop never calls DDS and never
// allocates). SIGINT/SIGTERM end the run cleanly (recording closed); a SIGKILL leaves a
// recording readable up to its last flush (at most 250 ms before the kill).
//
// Every adapter transition is printed as one line, for logs and tests:
//   event t_s=<since start> hand=<right|left> state=<disabled|released|engaged|fault>
//         reason=<hold reason, spaces as _> since_rx_ms=<since the last sample arrived>
//         since_valid_ms=<since the tick that applied the last valid sample, or enabled the
//         adapter (its stale window runs on this)> tick_gap_ms=<since the previous cycle's tick>
//         late_ms=<the loop's lateness since the last sample arrived: how much later than one
//         period after its arrival it was applied, plus the worst wake-up of any cycle since>
//         jump_mm=<target change at this tick> resyncs=<new streams adopted>
// With ticks on time (late_ms ~ 0), a stale stream holds at since_valid_ms in (18, 19] and
// since_rx_ms <= 20; a late OS wake-up adds at most late_ms to the wall-clock figure.
// (At a hold the target jumps to the measured tip — where the instrument is — by design.)
//
// --ui [ADDR:PORT] serves the live view of this side (app::LiveUi): the channels it records
// (same ids, schemas and CDR bytes) and the page's adapter commands, polled by the 1 kHz loop at
// the start of each cycle: engage = enable a disabled adapter (engaging itself is the console's
// pedal), disable, estop (latched until disable), scale (refused unless released). Release and
// hands-on input are refused: the pedal and the handles are on the console.

#include <fmt/core.h>
#include <signal.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/rate_loop.hpp"
#include "core/spsc_ring.hpp"
#include "core/units.hpp"
#include "follower/follower_arm.hpp"
#include "link/dds_transport.hpp"
#include "openmaster/command.hpp"
#include "openmaster/follower_side.hpp"
#include "openmaster/live_ui.hpp"
#include "openmaster/session_recorder.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_msgs.hpp"
#include "sim/follower_platform.hpp"
#include "sim/follower_world.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_follower {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

constexpr int64_t kPeriodNs = 1'000'000;  // 1 kHz

struct FollowerRunConfig {
  sim::FollowerWorldConfig follower_world;
  follower::FollowerConfig follower;  // adapter, rcm, instrument.mount_roll; geometry from world
  link::DdsConfig dds;
  double record_rate_hz = 500.0;  // follower_state recording rate, Hz
  double state_rate_hz = 200.0;   // FollowerState publication rate, Hz
  template <class V>
  void visit(V& v) {
    v("follower_world", follower_world);
    v("follower", follower);
    v("dds", dds);
    v("record_rate_hz", record_rate_hz);
    v("state_rate_hz", state_rate_hz);
  }
};

struct Options {
  std::string out;
  double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
  double follower_tau_s = -1.0;
  int rt_priority = 0;    // SCHED_FIFO priority of the 1 kHz loop and the DDS threads (0: off)
  app::LiveUiOptions ui;  // --ui
  FollowerRunConfig config;
};

// One sample handed from the DDS thread to the 1 kHz loop.
struct Incoming {
  link::MasterState state;
  int64_t receive_ns = 0;    // CLOCK_MONOTONIC at reception
  int64_t published_ns = 0;  // publication time on this machine's CLOCK_MONOTONIC (same host)
  bool malformed = false;
};
using IncomingRing = core::SpscRing<Incoming, 256>;

struct OutgoingState {
  int hand = 0;
  link::FollowerState state;
};
using OutgoingRing = core::SpscRing<OutgoingState, 256>;

std::atomic<bool> g_stop{false};
void on_stop_signal(int /*sig*/) { g_stop.store(true); }

record::ros::JointState make_joint_state(const char* frame) {
  record::ros::JointState js;
  for (int i = 0; i < 7; ++i) js.name.push_back(fmt::format("fr3_joint{}", i + 1));
  js.position.assign(7, 0.0);
  js.velocity.assign(7, 0.0);
  js.effort.assign(7, 0.0);
  js.header.frame_id = frame;
  return js;
}

std::string reason_token(link::HoldReason r) {
  std::string s = link::hold_reason_name(r);
  for (char& c : s) {
    if (c == ' ') c = '_';
  }
  return s;
}

int run_follower(const Options& o) {
  FollowerRunConfig cfg = o.config;
  if (o.follower_tau_s == 0.0) {
    cfg.follower.rcm.response = follower::Response::kFast;
  } else if (o.follower_tau_s > 0.0) {
    cfg.follower.rcm.response = follower::Response::kLag;
    cfg.follower.rcm.tau_s = o.follower_tau_s;
  }
  const std::string source_dir = OPENMASTER_SOURCE_DIR;
  std::unique_ptr<app::LiveUi> live;
  if (!app::open_live_ui(o.ui, source_dir, "openmaster follower", live)) return 2;
  if (live) {
    live->accept_only({record::LiveCommandKind::kEngage, record::LiveCommandKind::kDisable,
                       record::LiveCommandKind::kEstop, record::LiveCommandKind::kScale},
                      "the clutch pedal and the handles are on the console");
  }

  sim::FollowerWorld world(cfg.follower_world);
  const follower::FollowerConfig fcfg = sim::follower_config_for(cfg.follower, world);
  follower::validate(fcfg, "follower config (derived from the simulated platform)");
  std::array<std::unique_ptr<follower::FollowerArm>, 2> arms{
      std::make_unique<follower::FollowerArm>(link::Side::kRight, fcfg, world.robot(0)),
      std::make_unique<follower::FollowerArm>(link::Side::kLeft, fcfg, world.robot(1))};
  const double lag_s = fcfg.rcm.effective_tau_s() + fcfg.rcm.effective_dead_time_s();

  std::optional<app::SessionRecorder> rec;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    rec.emplace(fs::path(o.out) / "session.mcap", source_dir,
                record::StringMap{
                    {"command", "follower"},
                    {"transport", "dds"},
                    {"devices", "sim"},
                    {"follower_tau_s", fmt::format("{}", fcfg.rcm.effective_tau_s())},
                    {"follower_dead_time_s", fmt::format("{}", fcfg.rcm.effective_dead_time_s())},
                    {"follower_lag_s", fmt::format("{}", lag_s)}},
                /*lossless=*/false);
  }
  if (live) {
    rec->attach_live(live->server());  // before the 1 kHz loop (the only producer) starts
    live->start();
  }
  std::array<app::LiveHandStats, 2> page{};

  // --- DDS. ---
  link::DdsParticipant participant(cfg.dds);
  std::array<IncomingRing, 2> incoming;
  std::array<std::atomic<uint64_t>, 2> ring_overflow{};
  std::array<std::unique_ptr<link::MasterStateSubscriber>, 2> subs;
  std::array<std::unique_ptr<link::FollowerStatePublisher>, 2> pubs;
  for (std::size_t a = 0; a < 2; ++a) {
    const link::Side side = a == 0 ? link::Side::kRight : link::Side::kLeft;
    IncomingRing* ring = &incoming[a];
    std::atomic<uint64_t>* overflow = &ring_overflow[a];
    subs[a] = std::make_unique<link::MasterStateSubscriber>(
        participant, side,
        [ring, overflow](const link::MasterState& s, const link::ReceiveInfo& info) {
          Incoming in;
          in.state = s;
          in.receive_ns = info.receive_ns;
          // Same host: the writer's wall-clock source timestamp maps onto our monotonic clock.
          const int64_t latency =
              link::ros_time_from_steady_ns(info.receive_ns) - info.source_timestamp_ns;
          in.published_ns = info.receive_ns - std::max<int64_t>(0, latency);
          if (!ring->try_push(in)) overflow->fetch_add(1, std::memory_order_relaxed);
        },
        [ring, overflow, side](const link::SampleDrop& drop) {
          Incoming in;
          in.receive_ns = drop.receive_ns;
          in.malformed = true;
          if (!ring->try_push(in)) overflow->fetch_add(1, std::memory_order_relaxed);
          fmt::print(stderr, "follower: {} master_state dropped: {} (field '{}', {} bytes)\n",
                     link::side_name(side), link::drop_reason_name(drop.reason), drop.field,
                     drop.body_bytes);
        });
    pubs[a] = std::make_unique<link::FollowerStatePublisher>(participant, side);
  }
  fmt::print("  dds: domain {}, {} and {}; publishing {} and {}\n", participant.domain_id(),
             subs[0]->topic(), subs[1]->topic(), pubs[0]->topic(), pubs[1]->topic());

  OutgoingRing outgoing;
  std::atomic<bool> publisher_stop{false};
  std::atomic<uint64_t> publish_failures{0};
  std::thread publisher([&] {
    OutgoingState st;
    while (!publisher_stop.load(std::memory_order_relaxed)) {
      bool any = false;
      while (outgoing.try_pop(st)) {
        any = true;
        if (!pubs[static_cast<std::size_t>(st.hand)]->publish(st.state)) {
          publish_failures.fetch_add(1, std::memory_order_relaxed);
        }
      }
      if (!any) std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  });

  // --- The 1 kHz loop. ---
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  if (o.rt_priority > 0) app::set_realtime_priority("openmaster follower", o.rt_priority);
  core::SteadyClock clock;
  core::RateLoop loop(clock, kPeriodNs);
  const int64_t t0 = clock.now_ns();
  for (auto& arm : arms) {
    if (!arm->start(t0)) {
      fmt::print(stderr, "openmaster follower: the simulated FR3 gives no feedback\n");
      return 2;
    }
  }
  std::array<record::ros::JointState, 2> js{make_joint_state("right_fr3_base"),
                                            make_joint_state("left_fr3_base")};
  const auto record_every =
      std::max<int64_t>(1, std::llround(1000.0 / std::max(1.0, cfg.record_rate_hz)));
  const auto publish_every =
      std::max<int64_t>(1, std::llround(1000.0 / std::max(1.0, cfg.state_rate_hz)));
  const double step_s = world.timestep_s() * std::round(1e-3 / world.timestep_s());
  std::array<link::AdapterState, 2> last_state{arms[0]->adapter().state(),
                                               arms[1]->adapter().state()};
  std::array<link::HoldReason, 2> last_reason{arms[0]->adapter().reason(),
                                              arms[1]->adapter().reason()};
  std::array<int64_t, 2> last_rx_ns{0, 0};
  // For the event lines: the loop's lateness since the last valid sample arrived (see the
  // header).
  std::array<int64_t, 2> apply_late_ns{0, 0}, cycle_late_max_ns{0, 0};
  std::array<uint64_t, 2> received{0, 0}, malformed{0, 0}, engagements{0, 0};
  std::array<double, 2> max_step_mm{0.0, 0.0};
  std::array<uint32_t, 2> fs_seq{0, 0};
  int64_t cycles = 0;
  int64_t robot_failures = 0;
  const int64_t end_ns = o.duration_s > 0 ? t0 + core::s_to_ns(o.duration_s) : INT64_MAX;
  fmt::print("  follower: 1 kHz, real time{}\n",
             o.duration_s > 0 ? fmt::format(", {:.1f} s", o.duration_s) : ", until SIGINT/SIGTERM");
  std::fflush(stdout);

  int64_t last_slot_ns = -1;
  std::array<int64_t, 2> last_pub_ns{0, 0};
  loop.start();
  while (!g_stop.load(std::memory_order_relaxed)) {
    // The cycle's slot (deadline) is its time; a late wake-up that skipped slots advances the
    // simulated platform by every skipped millisecond, so the plant stays in wall-clock time.
    const int64_t now = loop.wait_next();
    const int64_t woke_ns = clock.now_ns();
    const int64_t slots =
        last_slot_ns < 0 ? 1 : std::max<int64_t>(1, (now - last_slot_ns) / kPeriodNs);
    // This cycle's wake-up against the slot one period after the previous one (a skipped slot
    // counts as a period late).
    const int64_t cycle_late_ns =
        last_slot_ns < 0 ? 0 : std::max<int64_t>(0, woke_ns - last_slot_ns - kPeriodNs);
    for (int64_t& l : cycle_late_max_ns) l = std::max(l, cycle_late_ns);
    last_slot_ns = now;
    if (now >= end_ns) break;
    record::LiveCommand cmd;
    while (live && live->poll(cmd)) {
      for (std::size_t a = 0; a < 2; ++a) {
        // Release and hand input are refused by LiveUi::accept_only before they reach the ring.
        if (record::for_hand(cmd.side, a)) {
          app::apply_adapter_command(cmd, arms[a]->adapter(), now, page[a]);
        }
      }
    }
    for (std::size_t a = 0; a < 2; ++a) {
      follower::FollowerArm& arm = *arms[a];
      const app::HandChannels* ch = rec ? &rec->channels(static_cast<int>(a)) : nullptr;
      const link::ToolTarget before = arm.adapter().target();
      Incoming in;
      while (incoming[a].try_pop(in)) {
        last_rx_ns[a] = in.receive_ns;
        if (in.malformed) {
          ++malformed[a];
          (void)arm.on_decode_error(now);
          continue;
        }
        ++received[a];
        const follower::AdapterEvent ev = arm.on_master_state(in.state, now);
        if (ev == follower::AdapterEvent::kEngaged) ++engagements[a];
        if (ev != follower::AdapterEvent::kDropped && arm.adapter().last_valid_rx_ns() == now) {
          apply_late_ns[a] = std::max<int64_t>(0, woke_ns - in.receive_ns - kPeriodNs);
          cycle_late_max_ns[a] = 0;
        }
        if (rec) {
          record::RecordLane& lane = rec->lane(0);
          // Logged at its publication time (same host, monotonic per hand), not at arrival: a
          // burst of samples after a stall on the console side keeps its true timing.
          const int64_t pub_ns = std::max(in.published_ns, last_pub_ns[a] + 1);
          last_pub_ns[a] = pub_ns;
          rec->push(lane, ch->master, in.state.seq, pub_ns, pub_ns, in.state);
          record::TimingMsg timing;
          timing.seq = in.state.seq;
          timing.side = static_cast<uint8_t>(a);
          timing.sampled_ns = in.published_ns;  // the console publishes as it samples
          timing.published_ns = in.published_ns;
          timing.received_ns = in.receive_ns;
          timing.target_updated_ns = ev == follower::AdapterEvent::kDropped ? -1 : now;
          rec->push(lane, ch->timing, in.state.seq, now, in.published_ns, timing);
          rec->push(lane, ch->tool_target, in.state.seq, now, now, arm.adapter().target());
        }
      }
      if (!arm.step(now)) ++robot_failures;
      const link::ToolTarget& after = arm.adapter().target();
      const double step_mm = std::sqrt(std::pow(after.tip_F_m[0] - before.tip_F_m[0], 2) +
                                       std::pow(after.tip_F_m[1] - before.tip_F_m[1], 2) +
                                       std::pow(after.tip_F_m[2] - before.tip_F_m[2], 2)) *
                             1e3;
      if (!before.hold && !after.hold) max_step_mm[a] = std::max(max_step_mm[a], step_mm);
      const link::AdapterState st = arm.adapter().state();
      const link::HoldReason why = arm.adapter().reason();
      if (st != last_state[a] || why != last_reason[a]) {
        fmt::print(
            "event t_s={:.4f} hand={} state={} reason={} since_rx_ms={:.2f} "
            "since_valid_ms={:.2f} tick_gap_ms={:.2f} late_ms={:.2f} jump_mm={:.4f} "
            "resyncs={}\n",
            core::ns_to_s(now - t0), a == 0 ? "right" : "left", link::adapter_state_name(st),
            reason_token(why),
            last_rx_ns[a] > 0 ? static_cast<double>(now - last_rx_ns[a]) * 1e-6 : -1.0,
            static_cast<double>(now - arm.adapter().last_valid_rx_ns()) * 1e-6,
            static_cast<double>(slots * kPeriodNs) * 1e-6,
            static_cast<double>(apply_late_ns[a] + cycle_late_max_ns[a]) * 1e-6, step_mm,
            arm.adapter().resyncs());
        std::fflush(stdout);
        last_state[a] = st;
        last_reason[a] = why;
      }
      if (cycles % publish_every == 0) {
        OutgoingState out;
        out.hand = static_cast<int>(a);
        out.state = arm.state();
        out.state.seq = fs_seq[a]++;
        out.state.rcm_deviation_m = world.rcm_deviation_m(static_cast<int>(a));
        (void)outgoing.try_push(out);
      }
      if (rec && cycles % record_every == 0) {
        link::FollowerState fs = arm.state();
        fs.rcm_deviation_m = world.rcm_deviation_m(static_cast<int>(a));  // the platform's truth
        rec->push(rec->lane(0), ch->follower_state, fs.seq, now, now, fs);
      }
      if (rec && cycles % 10 == 0) {
        auto& j = js[a];
        j.header.stamp = record::ros::Time::from_ns(now);
        const auto& fb = arm.feedback();
        for (std::size_t k = 0; k < 7; ++k) {
          j.position[k] = fb.q_rad[static_cast<int>(k)];
          j.velocity[k] = fb.qd_rad_s[static_cast<int>(k)];
        }
        rec->push(rec->lane(0), ch->follower_js, static_cast<uint32_t>(cycles), now, now, j);
      }
    }
    ++cycles;
    (void)world.step(step_s * static_cast<double>(slots));
  }
  const double wall_s = core::ns_to_s(clock.now_ns() - t0);
  for (auto& arm : arms) arm->stop();
  for (auto& s : subs) s.reset();  // no handler runs after this
  publisher_stop = true;
  publisher.join();

  const auto& ls = loop.stats();
  fmt::print(
      "\nfollower: {:.1f} s, {} cycles at 1 kHz, {} overruns, jitter mean {:.1f} us, max {:.1f} "
      "us\n",
      wall_s, cycles, ls.overruns, ls.jitter_ns.mean() * 1e-3, ls.jitter_ns.max() * 1e-3);
  bool ok = robot_failures == 0 && publish_failures.load() == 0;
  for (std::size_t a = 0; a < 2; ++a) {
    fmt::print(
        "  {:5s}: master states {} received, {} malformed, {} ring overflow, {} dropped as "
        "old, {} lost, {} resyncs, {} engagements, max target step {:.3f} mm, final {} ({})\n",
        a == 0 ? "right" : "left", received[a], malformed[a], ring_overflow[a].load(),
        arms[a]->adapter().dropped_samples(), arms[a]->adapter().lost_samples(),
        arms[a]->adapter().resyncs(), engagements[a], max_step_mm[a],
        link::adapter_state_name(arms[a]->adapter().state()),
        link::hold_reason_name(arms[a]->adapter().reason()));
  }
  fmt::print("  robot failures {}, follower_state write failures {}\n", robot_failures,
             publish_failures.load());
  if (live) {
    fmt::print("{}\n", live->summary_line());
    for (std::size_t a = 0; a < 2; ++a) {
      const app::LiveHandStats& p = page[a];
      fmt::print(
          "page   {}: engage {}, disable {}, estop {}, scale {} ({} refused), scale {:.3f}\n",
          a == 0 ? "right" : "left", p.engage, p.disable, p.estop, p.scale, p.scale_refused,
          arms[a]->adapter().scale());
    }
  }
  if (rec) {
    const record::RecorderStats st = rec->stop();
    fmt::print("record {} messages written, {} dropped: {}\n", st.written, st.dropped(),
               rec->path().string());
  }
  if (live) live->stop();
  return ok ? 0 : 1;
}

void setup(CLI::App& app) {
  struct Args {
    std::string config;
    std::string out;
    double duration_s = 0.0;
    double follower_tau_s = -1.0;
    int rt_priority = 0;
    int domain = -2;
    std::string ns;
    bool dump_config = false;
    app::LiveUiOptions ui;
  };
  auto args = std::make_shared<Args>();
  app.add_option("--config", args->config, "YAML overrides (see --dump-config)");
  app.add_option("--out", args->out, "record this side to DIR/session.mcap");
  app.add_option("--duration", args->duration_s, "wall seconds to run (0: until SIGINT/SIGTERM)")
      ->capture_default_str();
  app.add_option("--follower-tau", args->follower_tau_s,
                 "follower response time constant, s (0: fast; default: from config)");
  app.add_option("--domain", args->domain, "DDS domain (default: dds.domain_id / ROS_DOMAIN_ID)");
  app.add_option("--namespace", args->ns, "DDS topic namespace (default: dds.topic_namespace)");
  app.add_option("--rt-priority", args->rt_priority,
                 "SCHED_FIFO priority of the 1 kHz loop and CycloneDDS's threads (0: off)")
      ->check(CLI::Range(0, 99));
  app.add_flag("--dump-config", args->dump_config, "print the effective configuration and exit");
  CLI::Option* ui = app::add_live_ui_options(app, args->ui);
  app.callback([args, ui] {
    app::finish_live_ui_options(ui, args->ui);
    Options o;
    o.rt_priority = args->rt_priority;
    o.out = args->out;
    o.duration_s = args->duration_s;
    o.follower_tau_s = args->follower_tau_s;
    o.ui = args->ui;
    if (o.ui.enabled && o.out.empty()) o.out = app::default_ui_out_dir("follower").string();
    if (!args->config.empty()) core::apply_file(o.config, args->config);
    if (args->domain != -2) o.config.dds.domain_id = args->domain;
    if (!args->ns.empty()) o.config.dds.topic_namespace = args->ns;
    if (o.rt_priority > 0) o.config.dds.realtime_priority = o.rt_priority;
    if (args->dump_config) {
      fmt::print("{}", core::to_yaml(o.config));
      return;
    }
    if (o.duration_s < 0.0) {
      fmt::print(stderr, "openmaster follower: --duration must be >= 0 s, got {}\n", o.duration_s);
      throw cli::ExitCode{2};
    }
    fmt::print("OpenMaster follower: two FR3 arms (simulated), adapters + RCM at 1 kHz over DDS\n");
    const int code = run_follower(o);
    if (code != 0) throw cli::ExitCode{code};
  });
}

const openmaster::cli::Registration reg{
    "follower",
    "patient side over DDS: adapters + RCM on the simulated dual FR3, FollowerState back", &setup};

}  // namespace
}  // namespace openmaster::cmd_follower
