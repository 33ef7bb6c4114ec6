// `openmaster follower`: the patient-side process — session::FollowerSide (both hands'
// EndpointAdapter + RCM controller on the simulated dual-FR3 platform) fed only by MasterState
// samples received over DDS from `openmaster console --transport dds`, paced in real time at
// 1 kHz. Publishes each hand's FollowerState back (200 Hz) and records its side to MCAP.
//
//   openmaster follower [--out DIR] [--duration S] [--config FILE] [--domain N] [--namespace NS]
//                       [--endpoint sim|ros2_joint|crtk]
//
// Endpoint (config `endpoint`, --endpoint; docs/endpoints.md): `sim` drives the built-in
// simulated dual FR3 in this process; `ros2_joint` sends each arm's joint targets (7 joints and
// the jaw) over ROS 2 topics to an external robot or simulator and closes the loop on the joint
// states it reports (config `ros2_joint`: topics, message type, joint names, QoS, feedback window,
// divergence bound) — e.g. `openmaster robot-sim --endpoint ros2_joint`; the follower waits for
// the first feedback of both arms before it starts. `crtk` drives arms that own their RCM (a dVRK
// PSM, any CRTK robot, `openmaster robot-sim --endpoint crtk`; config `crtk`): each engaged
// hand's tool target goes out as servo_cp in the arm's RCM frame, the jaw as jaw/servo_jp; the
// follower enables the arms over state_command and starts once both report ENABLED, homed and a
// valid measured_cp.
//
// Threads: CycloneDDS's receive thread runs the subscribers' handlers, which only offer the
// decoded sample (or "malformed") to the side's per-hand lock-free ring; the 1 kHz loop steps the
// side (drain, adapters, arms, recording, platform); a publisher thread writes the side's
// FollowerState ring to DDS and an event printer thread prints its adapter events (the 1 kHz loop
// never calls DDS, never prints and never allocates; event format: session/follower_side.hpp).
// SIGINT/SIGTERM end the run cleanly (adapters disabled, recording closed); a SIGKILL leaves a
// recording readable up to its last flush (at most 250 ms before the kill).
//
// --ui [ADDR:PORT] serves the live view of this side: the channels it records and the page's
// adapter commands, polled by the 1 kHz loop at the start of each cycle: engage = enable a
// disabled adapter (engaging itself is the console's pedal), disable, estop (latched until
// disable), scale (refused unless released). Release and hands-on input are refused: the pedal
// and the handles are on the console.
//
// One console per arm (issue 18 item 6): each hand is bound to ONE master-state writer when its
// adapter is enabled (the first sample of an allowed writer after enable binds it). Samples of
// any other writer are rejected before the adapter — counted per writer, printed at the end and
// in DIR/summary.json ("dds") — and while such a writer is present the hand holds with
// `second_source` (the bound console does not keep control: someone else believes they drive
// this arm, so neither does). Changing the bound console takes disable → enable (the page's, or
// --commands); a console that restarts with the same identity (its DDS writer is new) is re-bound
// once the old writer has been silent for rebind_silence_s. --allow-console NAME (repeatable;
// config `allow_consoles`) accepts master states only from consoles announcing NAME
// (`openmaster console --console-id NAME`, USER_DATA "openmaster.console=NAME;").
// --commands FILE reads page commands as JSON lines ({"cmd":"disable","side":"right"},
// {"cmd":"engage","side":"right"} = enable, estop, scale) from FILE (a FIFO or a file that grows;
// read as it grows, on a thread of its own), applied by the 1 kHz loop like the page's.

#include <fcntl.h>
#include <fmt/core.h>
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/rate_loop.hpp"
#include "core/realtime.hpp"
#include "core/spsc_ring.hpp"
#include "core/units.hpp"
#include "follower/crtk_robot.hpp"
#include "follower/endpoint.hpp"
#include "follower/ros2_joint_robot.hpp"
#include "live/live_commands.hpp"
#include "openmaster/command.hpp"
#include "openmaster/command_file.hpp"
#include "openmaster/dds_ends.hpp"
#include "openmaster/envelope_check.hpp"
#include "openmaster/live_ui.hpp"
#include "session/follower_side.hpp"
#include "session/session_recorder.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_follower {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

struct FollowerRunConfig {
  follower::EndpointKind endpoint = follower::EndpointKind::kSim;
  follower::Ros2JointConfig ros2_joint;  // endpoint ros2_joint
  follower::CrtkConfig crtk;             // endpoint crtk
  sim::FollowerWorldConfig follower_world;
  follower::FollowerConfig follower;  // adapter, rcm, instrument.mount_roll; geometry from world
  link::DdsConfig dds;
  double record_rate_hz = 500.0;  // follower_state recording rate, Hz
  double state_rate_hz = 200.0;   // FollowerState publication rate, Hz
  // Console identities whose master states may drive the arms (empty: any single console).
  std::vector<std::string> allow_consoles;
  // A second master-state writer counts as present this long after its last sample, s.
  double second_source_window_s = 0.5;
  // Silence of the bound writer after which a writer of the same identity is re-bound, s.
  double rebind_silence_s = 0.5;
  template <class V>
  void visit(V& v) {
    v.choice("endpoint", endpoint,
             {{"sim", follower::EndpointKind::kSim},
              {"ros2_joint", follower::EndpointKind::kRos2Joint},
              {"crtk", follower::EndpointKind::kCrtk}});
    v("ros2_joint", ros2_joint);
    v("crtk", crtk);
    v("follower_world", follower_world);
    v("follower", follower);
    v("dds", dds);
    v("record_rate_hz", record_rate_hz);
    v("state_rate_hz", state_rate_hz);
    v("allow_consoles", allow_consoles);
    v("second_source_window_s", second_source_window_s);
    v("rebind_silence_s", rebind_silence_s);
  }
};

struct Options {
  std::string out;
  double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
  double follower_tau_s = -1.0;
  int rt_priority = 0;     // SCHED_FIFO priority of the 1 kHz loop and the DDS threads (0: off)
  live::LiveUiOptions ui;  // --ui
  std::string commands;    // --commands FILE
  FollowerRunConfig config;
  std::vector<core::UnsafeOverride> unsafe_overrides;  // let through by the file's list
};

std::atomic<bool> g_stop{false};
void on_stop_signal(int /*sig*/) { g_stop.store(true); }

void print_figures(const session::FollowerSide& side, const core::RateLoopStats& ls, double wall_s,
                   uint64_t publish_failures) {
  fmt::print(
      "\nfollower: {:.1f} s, {} cycles at 1 kHz, {} overruns, jitter mean {:.1f} us, max {:.1f} "
      "us\n",
      wall_s, side.cycles(), ls.overruns, ls.jitter_ns.mean() * 1e-3, ls.jitter_ns.max() * 1e-3);
  for (int a = 0; a < 2; ++a) {
    const session::FollowerArmFigures f = side.figures(a);
    const follower::EndpointAdapter& ad = side.arm(a).adapter();
    fmt::print(
        "  {:5s}: master states {} received, {} malformed, {} ring overflow, {} dropped as "
        "old, {} lost, {} resyncs, {} engagements, max target step {:.3f} mm, final {} ({})\n",
        a == 0 ? "right" : "left", f.received, f.malformed, f.ring_overflow, ad.dropped_samples(),
        ad.lost_samples(), ad.resyncs(), f.engagements, f.max_step_mm,
        link::adapter_state_name(ad.state()), link::hold_reason_name(ad.reason()));
  }
  fmt::print("  robot failures {}, follower_state write failures {}, events dropped {}\n",
             side.robot_failures(), publish_failures, side.events_dropped());
}

// The endpoint's holds of one arm by reason.
void print_holds(const session::FollowerSide& side, int a) {
  std::string holds;
  for (const auto ef :
       {follower::EndpointFault::kNoFeedback, follower::EndpointFault::kFeedbackStale,
        follower::EndpointFault::kFeedbackMalformed, follower::EndpointFault::kFeedbackFrozen,
        follower::EndpointFault::kDiverged, follower::EndpointFault::kRobotFault,
        follower::EndpointFault::kRobotNotReady}) {
    holds += fmt::format(" {} {}", follower::endpoint_fault_name(ef), side.endpoint_holds(a, ef));
  }
  fmt::print("  {:5s}: endpoint holds:{}\n", a == 0 ? "right" : "left", holds);
}

// The external endpoint of both arms (ros2_joint or crtk): set-up, start, figures, stop.
struct ExternalArms {
  std::array<std::unique_ptr<follower::Ros2JointRobot>, 2> joint;
  std::array<std::unique_ptr<follower::CrtkRobot>, 2> crtk;

  [[nodiscard]] std::array<follower::FollowerRobot*, 2> robots() const {
    if (crtk[0]) return {crtk[0].get(), crtk[1].get()};
    return {joint[0].get(), joint[1].get()};
  }
  [[nodiscard]] bool any() const { return joint[0] || crtk[0]; }

  // Both arms, each waiting for its first valid feedback (crtk: enabled, homed, a valid pose);
  // false (printed) when one does not come within start_timeout_s.
  bool open(const FollowerRunConfig& cfg, link::DdsParticipant& participant) {
    if (cfg.endpoint == follower::EndpointKind::kCrtk) return open_crtk(cfg.crtk, participant);
    return open_joint(cfg.ros2_joint, participant);
  }

  bool open_joint(const follower::Ros2JointConfig& c, link::DdsParticipant& participant) {
    joint[0] = std::make_unique<follower::Ros2JointRobot>(participant, link::Side::kRight, c);
    joint[1] = std::make_unique<follower::Ros2JointRobot>(participant, link::Side::kLeft, c);
    for (const auto& r : joint) {
      fmt::print(
          "  endpoint ros2_joint: commands on {} ({}), feedback from {}: waiting up to "
          "{:.0f} s for the first joint state\n",
          r->command_topic(),
          c.command_type == follower::JointCommandType::kJointState ? "sensor_msgs/msg/JointState"
          : c.command_type == follower::JointCommandType::kFloat64MultiArray
              ? "std_msgs/msg/Float64MultiArray"
              : "trajectory_msgs/msg/JointTrajectory",
          r->feedback_topic(), c.start_timeout_s);
      std::fflush(stdout);
      if (!r->wait_for_feedback(core::s_to_ns(c.start_timeout_s))) {
        fmt::print(stderr,
                   "openmaster follower: no valid joint state on {} within {:.0f} s "
                   "(ros2_joint.start_timeout_s): is the robot running, on this domain and "
                   "namespace, with joint names {}?\n",
                   r->feedback_topic(), c.start_timeout_s,
                   fmt::format("{}", fmt::join(c.joint_names, ", ")));
        return false;
      }
    }
    return true;
  }

  bool open_crtk(const follower::CrtkConfig& c, link::DdsParticipant& participant) {
    crtk[0] = std::make_unique<follower::CrtkRobot>(participant, link::Side::kRight, c);
    crtk[1] = std::make_unique<follower::CrtkRobot>(participant, link::Side::kLeft, c);
    for (const auto& r : crtk) {
      fmt::print(
          "  endpoint crtk: servo_cp on {}, measured_cp from {}: waiting up to {:.0f} s for the "
          "arm to be ENABLED and homed{}\n",
          r->servo_topic(), r->feedback_topic(), c.start_timeout_s,
          c.enable_on_start ? " (sending enable / home)" : "");
      std::fflush(stdout);
      if (!r->wait_until_ready(core::s_to_ns(c.start_timeout_s))) {
        fmt::print(stderr,
                   "openmaster follower: the CRTK arm of {} is not ready within {:.0f} s "
                   "(crtk.start_timeout_s; operating state {}{}): is it running, on this domain, "
                   "enabled and homed?\n",
                   r->feedback_topic(), c.start_timeout_s,
                   link::crtk_state_name(r->operating_state()), r->ready() ? ", ready" : "");
        return false;
      }
    }
    return true;
  }

  // On the 1 kHz thread, right before the arms start: publisher priority, fresh feedback.
  bool prepare(int rt_priority) {
    for (auto& r : joint) {
      if (r && !prepare_one(*r, r->command_topic(), r->feedback_topic(), rt_priority)) return false;
    }
    for (auto& r : crtk) {
      if (r && !prepare_one(*r, r->servo_topic(), r->feedback_topic(), rt_priority)) return false;
    }
    return true;
  }

  template <class Robot>
  static bool prepare_one(Robot& r, const std::string& out, const std::string& in, int prio) {
    if (prio > 0 && !r.set_publisher_priority(prio)) {
      fmt::print(stderr,
                 "openmaster follower: SCHED_FIFO {} refused for the command publisher of "
                 "{} (it runs time-shared)\n",
                 prio, out);
    }
    if (!r.prime(core::s_to_ns(1.0))) {
      fmt::print(stderr, "openmaster follower: the feedback on {} stopped during setup ({})\n", in,
                 follower::endpoint_fault_name(r.endpoint_fault()));
      return false;
    }
    return true;
  }

  void stop() {
    for (auto& r : joint) {
      if (r) r->stop();
    }
    for (auto& r : crtk) {
      if (r) r->stop();
    }
  }

  // The endpoint's figures per arm, and its holds by reason.
  void print(const session::FollowerSide& side) const {
    for (int a = 0; a < 2; ++a) {
      const auto i = static_cast<std::size_t>(a);
      const char* hand = a == 0 ? "right" : "left";
      if (joint[i]) {
        const follower::Ros2JointRobot& r = *joint[i];
        const follower::Ros2JointFigures f = r.figures();
        fmt::print(
            "  {:5s}: endpoint ros2_joint: {} commands sent on {} ({} failed, {} dropped, {} "
            "withheld while held), {} feedback samples on {} ({} malformed), longest feedback "
            "gap {:.2f} ms, largest divergence {:.4f} rad\n",
            hand, f.commands_sent, r.command_topic(), f.command_failures, f.commands_dropped,
            f.commands_withheld, f.feedback_received, r.feedback_topic(), f.feedback_malformed,
            f.max_feedback_gap_ms, f.max_divergence_rad);
      }
      if (crtk[i]) {
        const follower::CrtkRobot& r = *crtk[i];
        const follower::CrtkFigures f = r.figures();
        fmt::print(
            "  {:5s}: endpoint crtk: {} servo_cp sent on {}, {} jaw/servo_jp ({} failed, {} "
            "dropped, {} withheld while held), {} state commands, {} measured_cp on {} ({} "
            "invalid, {} malformed), longest feedback gap {:.2f} ms, operating state {}\n",
            hand, f.servo_sent, r.servo_topic(), f.jaw_sent, f.send_failures, f.commands_dropped,
            f.commands_withheld, f.state_commands, f.feedback_received, r.feedback_topic(),
            f.feedback_invalid, f.feedback_malformed, f.max_feedback_gap_ms,
            link::crtk_state_name(r.operating_state()));
      }
      print_holds(side, a);
    }
  }
};

// Each hand's master-state sources: the bound writer and every writer seen, with its counts.
nlohmann::json source_figures(const session::FollowerSide& side, const app::FollowerDdsLink& dds,
                              const link::DdsConfig& cfg) {
  nlohmann::json j;
  j["identity"] = link::dds_identity(cfg);
  j["allow_consoles"] = dds.allow_consoles();
  for (int a = 0; a < 2; ++a) {
    const link::SourceGate& g = side.source_gate(a);
    const session::FollowerArmFigures f = side.figures(a);
    const char* hand = a == 0 ? "right" : "left";
    nlohmann::json h;
    h["bound"] = nullptr;
    if (g.bound()) {
      const link::WriterInfo w = dds.writer(a, g.bound_source().writer);
      h["bound"] = {{"writer", fmt::format("{:x}", g.bound_source().writer)},
                    {"guid", w.guid},
                    {"console", w.identity}};
    }
    h["binds"] = g.binds();
    h["rebinds"] = g.rebinds();
    h["rejected"] = g.rejected_total();
    h["second_source_holds"] = f.second_source_holds;
    h["writers_overflow"] = g.writers_overflow();
    nlohmann::json ws = nlohmann::json::array();
    for (const link::WriterCount& c : g.writers()) {
      const link::WriterInfo w = dds.writer(a, c.writer);
      ws.push_back({{"writer", fmt::format("{:x}", c.writer)},
                    {"guid", w.guid},
                    {"console", w.identity},
                    {"allowed", c.allowed},
                    {"accepted", c.accepted},
                    {"rejected", c.rejected}});
      fmt::print(
          "  {:5s}: master-state writer {:x} (console '{}', guid {}){}: {} accepted, {} "
          "rejected{}\n",
          hand, c.writer, w.identity, w.guid,
          g.bound() && g.bound_source().writer == c.writer ? " [bound]" : "", c.accepted,
          c.rejected, c.allowed ? "" : " (not on the allow-list)");
    }
    h["writers"] = ws;
    fmt::print(
        "  {:5s}: {} samples of other writers rejected, {} second-source holds, {} binds, {} "
        "rebinds\n",
        hand, g.rejected_total(), f.second_source_holds, g.binds(), g.rebinds());
    j[hand] = h;
  }
  return j;
}

// DIR/summary.json gains "dds" and "unsafe_overrides" (kept beside whatever else the file already
// holds).
void write_summary(const fs::path& dir, const nlohmann::json& dds,
                   const std::vector<core::UnsafeOverride>& unsafe_overrides) {
  const fs::path p = dir / "summary.json";
  nlohmann::json doc = nlohmann::json::object();
  if (fs::exists(p)) {
    std::ifstream in(p);
    doc = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (!doc.is_object()) doc = nlohmann::json::object();
  }
  doc["command"] = "follower";
  doc["dds"] = dds;
  doc["unsafe_overrides"] = session::overrides_json(unsafe_overrides);
  std::ofstream(p) << doc.dump(2) << "\n";
}

// What the live page asked of each arm.
void print_page_stats(session::FollowerSide& side) {
  for (int a = 0; a < 2; ++a) {
    const session::LiveHandStats& p = side.page_stats(a);
    fmt::print("page   {}: engage {}, disable {}, estop {}, scale {} ({} refused), scale {:.3f}\n",
               a == 0 ? "right" : "left", p.engage, p.disable, p.estop, p.scale, p.scale_refused,
               side.arm(a).adapter().scale());
  }
}

int run_follower(const Options& o) {
  FollowerRunConfig cfg = o.config;
  session::apply_follower_tau(cfg.follower, o.follower_tau_s);
  const std::string source_dir = OPENMASTER_SOURCE_DIR;
  std::unique_ptr<live::LiveUi> live;
  if (!app::open_live_ui(o.ui, source_dir, "openmaster follower", live)) return 2;
  if (live) {
    live->accept_only({live::LiveCommandKind::kEngage, live::LiveCommandKind::kDisable,
                       live::LiveCommandKind::kEstop, live::LiveCommandKind::kScale},
                      "the clutch pedal and the handles are on the console");
  }
  const session::FollowerSideOptions side_options{
      .record_rate_hz = cfg.record_rate_hz, .state_rate_hz = cfg.state_rate_hz, .events = true};
  std::unique_ptr<link::DdsParticipant> endpoint_participant;
  ExternalArms robots;
  std::unique_ptr<session::FollowerSide> side_ptr;
  if (cfg.endpoint != follower::EndpointKind::kSim) {
    endpoint_participant = std::make_unique<link::DdsParticipant>(cfg.dds);
    if (!robots.open(cfg, *endpoint_participant)) return 2;
    side_ptr = std::make_unique<session::FollowerSide>(cfg.follower_world, cfg.follower,
                                                       side_options, cfg.endpoint, robots.robots());
  } else {
    side_ptr =
        std::make_unique<session::FollowerSide>(cfg.follower_world, cfg.follower, side_options);
  }
  session::FollowerSide& side = *side_ptr;
  side.set_source_gate({.presence_window_ns = core::s_to_ns(cfg.second_source_window_s),
                        .rebind_silence_ns = core::s_to_ns(cfg.rebind_silence_s)});
  std::unique_ptr<app::CommandFile> commands;
  if (!o.commands.empty()) commands = std::make_unique<app::CommandFile>(o.commands, "follower");
  const follower::RcmConfig& rcm = side.config().rcm;
  std::optional<session::SessionRecorder> rec;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    record::StringMap meta{{"command", "follower"},
                           {"transport", "dds"},
                           {"devices", "sim"},
                           {"follower_tau_s", fmt::format("{}", rcm.effective_tau_s())},
                           {"follower_dead_time_s", fmt::format("{}", rcm.effective_dead_time_s())},
                           {"follower_lag_s", fmt::format("{}", side.lag_s())},
                           {"unsafe_overrides", session::overrides_metadata(o.unsafe_overrides)}};
    if (cfg.endpoint != follower::EndpointKind::kSim) {
      meta["endpoint"] = follower::endpoint_kind_name(cfg.endpoint);
      meta["devices"] = "external";
    }
    rec.emplace(
        fs::path(o.out) / "session.mcap", source_dir, meta, /*lossless=*/false,
        /*practice=*/side.world().practice() && side.endpoint() == follower::EndpointKind::kSim);
    side.record_to(&*rec, 0, /*record_master=*/true);
  }
  if (live) {
    rec->attach_live(live->server());  // before the 1 kHz loop (the only producer) starts
    live->start();
  }
  session::EventPrinter events(side.events(), stdout);
  app::FollowerDdsLink dds(cfg.dds, side, cfg.allow_consoles);

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  if (o.rt_priority > 0) core::set_realtime_priority("openmaster follower", o.rt_priority);
  core::SteadyClock clock;
  core::RateLoop loop(clock, session::kFollowerPeriodNs);
  if (!robots.prepare(o.rt_priority)) return 2;
  const int64_t t0 = clock.now_ns();
  if (!side.start(t0)) {
    fmt::print(stderr, "openmaster follower: the {} FR3 gives no feedback\n",
               cfg.endpoint == follower::EndpointKind::kSim ? "simulated" : "external");
    return 2;
  }
  const int64_t end_ns = o.duration_s > 0 ? t0 + core::s_to_ns(o.duration_s) : INT64_MAX;
  fmt::print("  follower: 1 kHz, real time{}\n",
             o.duration_s > 0 ? fmt::format(", {:.1f} s", o.duration_s) : ", until SIGINT/SIGTERM");
  std::fflush(stdout);
  loop.start();
  while (!g_stop.load(std::memory_order_relaxed)) {
    // The cycle's slot (deadline) is its time; a late wake-up that skipped slots advances the
    // simulated platform by every skipped millisecond, so the plant stays in wall-clock time.
    const int64_t now = loop.wait_next();
    const int64_t woke_ns = clock.now_ns();
    if (now >= end_ns) break;
    live::LiveCommand cmd;
    while (live && live->poll(cmd)) side.apply_page_command(cmd, now);
    while (commands && commands->poll(cmd)) side.apply_page_command(cmd, now);
    side.step(now, woke_ns);
  }
  const double wall_s = core::ns_to_s(clock.now_ns() - t0);
  side.stop();
  dds.stop();
  events.stop();
  robots.stop();
  print_figures(side, loop.stats(), wall_s, dds.publish_failures());
  if (robots.any()) robots.print(side);
  const nlohmann::json sources = source_figures(side, dds, cfg.dds);
  if (live) {
    fmt::print("{}\n", live->summary_line());
    print_page_stats(side);
  }
  if (rec) {
    const record::RecorderStats st = rec->stop();
    fmt::print("record {} messages written, {} dropped: {}\n", st.written, st.dropped(),
               rec->path().string());
  }
  if (!o.out.empty()) write_summary(o.out, sources, o.unsafe_overrides);
  if (live) live->stop();
  // An external endpoint's failed reads are holds with a reason (printed above), not errors.
  const bool robot_ok = side.robot_failures() == 0 || cfg.endpoint != follower::EndpointKind::kSim;
  return robot_ok && dds.publish_failures() == 0 ? 0 : 1;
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
    live::LiveUiOptions ui;
    std::vector<std::string> allow_console;
    std::string follower_id;
    std::string commands;
    std::string endpoint;
    std::string scene;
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
  app.add_option("--allow-console", args->allow_console,
                 "accept master states only from this console identity (repeatable; adds to "
                 "allow_consoles)");
  app.add_option("--follower-id", args->follower_id,
                 "this follower's identity in its FollowerState writers (default: dds.identity, "
                 "else the host name)");
  app.add_option("--commands", args->commands,
                 "read page commands as JSON lines from FILE (a FIFO or a growing file)");
  app.add_option("--endpoint", args->endpoint,
                 "what drives the arms: sim (built-in simulated FR3), ros2_joint (joint targets "
                 "over ROS 2), crtk (default: config `endpoint`)")
      ->check(CLI::IsMember({"sim", "ros2_joint", "crtk"}));
  app.add_option("--scene", args->scene,
                 "the simulated FR3s' scene (endpoint sim): bench | practice (instruments with a "
                 "wrist and jaws, pieces, a soft sac; default: config follower_world.practice)")
      ->check(CLI::IsMember({"bench", "practice"}));
  app.add_flag("--dump-config", args->dump_config, "print the effective configuration and exit");
  CLI::Option* ui = app::add_live_ui_options(app, args->ui);
  app.callback([args, ui] {
    app::finish_live_ui_options(ui, args->ui);
    Options o;
    o.commands = args->commands;
    o.rt_priority = args->rt_priority;
    o.out = args->out;
    o.duration_s = args->duration_s;
    o.follower_tau_s = args->follower_tau_s;
    o.ui = args->ui;
    if (o.ui.enabled && o.out.empty()) o.out = app::default_ui_out_dir("follower").string();
    std::vector<std::string> named_overrides;  // the file's `unsafe_overrides:`
    if (!args->config.empty()) core::apply_file(o.config, args->config, &named_overrides);
    if (args->endpoint == "sim") o.config.endpoint = follower::EndpointKind::kSim;
    if (args->endpoint == "ros2_joint") o.config.endpoint = follower::EndpointKind::kRos2Joint;
    if (args->endpoint == "crtk") o.config.endpoint = follower::EndpointKind::kCrtk;
    if (args->domain != -2) o.config.dds.domain_id = args->domain;
    if (!args->ns.empty()) o.config.dds.topic_namespace = args->ns;
    if (o.rt_priority > 0) o.config.dds.realtime_priority = o.rt_priority;
    if (!args->follower_id.empty()) o.config.dds.identity = args->follower_id;
    for (const auto& name : args->allow_console) o.config.allow_consoles.push_back(name);
    if (!args->scene.empty()) o.config.follower_world.practice.enabled = args->scene == "practice";
    if (o.config.follower_world.practice.enabled &&
        o.config.endpoint != follower::EndpointKind::kSim) {
      fmt::print(stderr,
                 "openmaster follower: the practice scene is the simulated FR3s' (endpoint sim); "
                 "endpoint {} drives other arms\n",
                 follower::endpoint_kind_name(o.config.endpoint));
      throw cli::ExitCode{2};
    }
    o.unsafe_overrides = app::enforce_envelope_or_exit(o.config, named_overrides, args->config,
                                                       "openmaster follower");
    if (args->dump_config) {
      fmt::print("{}{}", core::to_yaml(o.config), session::overrides_yaml(named_overrides));
      return;
    }
    if (o.duration_s < 0.0) {
      fmt::print(stderr, "openmaster follower: --duration must be >= 0 s, got {}\n", o.duration_s);
      throw cli::ExitCode{2};
    }
    const char* source = args->config.empty() ? "follower config" : args->config.c_str();
    if (o.config.endpoint == follower::EndpointKind::kRos2Joint) {
      follower::validate(o.config.ros2_joint, source);
    }
    if (o.config.endpoint == follower::EndpointKind::kCrtk)
      follower::validate(o.config.crtk, source);
    fmt::print("OpenMaster follower: two FR3 arms ({}), adapters + RCM at 1 kHz over DDS\n",
               o.config.endpoint == follower::EndpointKind::kSim
                   ? "simulated"
                   : fmt::format("endpoint {}", follower::endpoint_kind_name(o.config.endpoint)));
    const int code = run_follower(o);
    if (code != 0) throw cli::ExitCode{code};
  });
}

const openmaster::cli::Registration reg{
    "follower",
    "patient side over DDS: adapters + RCM on the simulated dual FR3, FollowerState back", &setup};

}  // namespace
}  // namespace openmaster::cmd_follower
