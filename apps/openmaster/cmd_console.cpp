// `openmaster console`: the console process — both hands' operator-side cycle (session::
// ConsoleSide: arm Eq. 1, wrist law, grasp, clutch, master-state estimate) at 200 Hz.
//   openmaster console --devices sim        # simulated devices on the MuJoCo leader rig
//   openmaster console --devices emulated   # the real drivers against the protocol emulators
//                                           # (virtual CAN, pty, pipe) backed by the same rig
// The hands are moved by the seeded operator timeline (--scenario procedure|bench|clutch, --seed:
// the same segments and seeds as `openmaster sim`). --out DIR records the session through the
// same channel mapping as `sim` (session/channels.hpp). With --transport dds each hand's
// MasterState and its CRTK view are published and the follower's FollowerState is received
// (counted, recorded, its longest silence reported); it then always runs paced to the wall clock.
// --ui serves the live view of this side: the channels it records and the page's pedal commands
// per hand (session::PageClutch: engage / release / disable / estop with its latch).
//
// Safe stop: the hands are activated first; whatever ends the run afterwards — its end, SIGINT or
// SIGTERM, an error opening the recording, the live view or DDS — the ConsoleSide deactivates
// every activated hand once as it leaves scope, and the stop is reported on stderr.

#include <fmt/core.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/realtime.hpp"
#include "core/units.hpp"
#include "link/dds_transport.hpp"
#include "openmaster/command.hpp"
#include "openmaster/live_ui.hpp"
#include "session/channels.hpp"
#include "session/console_rig.hpp"
#include "session/console_side.hpp"
#include "session/operator_timeline.hpp"
#include "session/page_control.hpp"
#include "session/session_recorder.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_console {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

std::atomic<bool> g_stop{false};
extern "C" void on_console_signal(int /*sig*/) { g_stop.store(true); }

// Everything `--config FILE` may set (every section optional).
struct ConsoleRunConfig {
  sim::SimConsoleConfig console;   // rig, scheduler, grasp sensor model
  devices::DevicesConfig devices;  // drivers (emulated: config/devices_emulated.yaml by default)
  leader::LeaderConfig right = leader::default_leader_config(leader::Side::kRight);
  leader::LeaderConfig left = leader::default_leader_config(leader::Side::kLeft);
  sim::OperatorConfig operator_model;
  session::ArmCalibration calibration = session::ArmCalibration::kOracle;  // Eq. 1 S_g, τ_b
  std::string piper_firmware = "S-V1.8-8";                                 // emulated PiPERs
  link::DdsConfig dds;                                                     // --transport dds
  template <class V>
  void visit(V& v) {
    v("console", console);
    v("devices", devices);
    v("right", right);
    v("left", left);
    v("operator", operator_model);
    v.choice("calibration", calibration,
             {{"oracle", session::ArmCalibration::kOracle},
              {"config", session::ArmCalibration::kConfig}});
    v("piper_firmware", piper_firmware);
    v("dds", dds);
  }
};

struct ConsoleRunOptions {
  devices::DeviceBackend devices = devices::DeviceBackend::kEmulated;
  session::Scenario scenario = session::Scenario::kProcedure;
  uint64_t seed = 0;  // 0: the config's seeds as they are
  double duration_s = 30.0;
  bool realtime = false;
  std::string out;
  bool dds = false;           // --transport dds
  double dds_wait_s = 0.0;    // wait this long for a follower to match before starting
  int rt_priority = 0;        // SCHED_FIFO priority of the cycle and the DDS threads (0: off)
  live::LiveUiOptions ui;     // --ui
  ConsoleRunConfig config;
};

// The console's end of the DDS link: per hand a MasterState publisher, its CRTK view and a
// FollowerState subscriber (received on CycloneDDS's thread, recorded on lane 1).
struct ConsoleDdsLink {
  std::unique_ptr<link::DdsParticipant> participant;
  std::array<std::unique_ptr<link::MasterStatePublisher>, 2> master;
  std::array<std::unique_ptr<link::CrtkViewPublisher>, 2> view;
  std::array<std::unique_ptr<link::FollowerStateSubscriber>, 2> follower;
  std::array<std::atomic<int64_t>, 2> follower_last_rx_ns{};
  std::array<std::atomic<int64_t>, 2> follower_max_gap_ns{};
  std::array<std::atomic<uint64_t>, 2> follower_received{};
  std::array<std::atomic<uint8_t>, 2> follower_state{};
  std::atomic<uint64_t> write_failures{0};
  std::mutex record_mutex;  // both hands' callbacks may run on different DDS threads: one lane

  void publish(std::size_t a, const link::MasterState& ms) noexcept {
    const bool ok = master[a]->publish(ms) && view[a]->publish(ms, link::ros_time_now_ns());
    if (!ok) write_failures.fetch_add(1, std::memory_order_relaxed);
  }
  void operating_state(link::CrtkState state) {
    for (auto& v : view) (void)v->publish_operating_state(state, true, false, link::ros_time_now_ns());
  }
  ~ConsoleDdsLink() {
    for (auto& f : follower) f.reset();  // no callback after this
  }
};

// Opens the DDS end (throws with CycloneDDS's reason); returns nullptr when no follower matched
// within wait_s (> 0).
std::unique_ptr<ConsoleDdsLink> open_dds(const link::DdsConfig& cfg, session::SessionRecorder* rec,
                                         double wait_s) {
  auto dds = std::make_unique<ConsoleDdsLink>();
  dds->participant = std::make_unique<link::DdsParticipant>(cfg);
  for (std::size_t a = 0; a < 2; ++a) {
    const link::Side side = a == 0 ? link::Side::kRight : link::Side::kLeft;
    dds->master[a] = std::make_unique<link::MasterStatePublisher>(*dds->participant, side);
    dds->view[a] = std::make_unique<link::CrtkViewPublisher>(*dds->participant, side);
    ConsoleDdsLink* d = dds.get();
    dds->follower[a] = std::make_unique<link::FollowerStateSubscriber>(
        *dds->participant, side,
        [d, rec, a](const link::FollowerState& fs, const link::ReceiveInfo& info) {
          const int64_t last = d->follower_last_rx_ns[a].exchange(info.receive_ns);
          if (last > 0 && info.receive_ns - last > d->follower_max_gap_ns[a].load()) {
            d->follower_max_gap_ns[a].store(info.receive_ns - last);
          }
          d->follower_received[a].fetch_add(1);
          d->follower_state[a].store(static_cast<uint8_t>(fs.state));
          if (rec != nullptr) {
            const std::lock_guard lock(d->record_mutex);
            rec->push(rec->lane(1), rec->channels(static_cast<int>(a)).follower_state, fs.seq,
                      info.receive_ns, info.receive_ns, fs);
          }
        },
        [side](const link::SampleDrop& drop) {
          fmt::print(stderr, "console: {} follower_state dropped: {} ({})\n",
                     link::side_name(side), link::drop_reason_name(drop.reason), drop.field);
        });
  }
  fmt::print("  dds: domain {}, {} and {} (+ CRTK view), interface {}\n",
             dds->participant->domain_id(), dds->master[0]->topic(), dds->master[1]->topic(),
             cfg.network_interface.empty() ? "(any)" : cfg.network_interface);
  if (wait_s > 0.0) {
    const auto timeout = static_cast<int64_t>(wait_s * 1e9);
    if (!dds->master[0]->wait_for_subscribers(1, timeout) ||
        !dds->master[1]->wait_for_subscribers(1, timeout)) {
      return nullptr;
    }
    // Matching our writers does not yet mean the readers know them: let discovery settle.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    fmt::print("  dds: follower matched on both hands\n");
  }
  dds->operating_state(link::CrtkState::kEnabled);
  std::fflush(stdout);
  return dds;
}

// Reports the safe stop on stderr when it leaves scope (after the side has stopped).
struct StopReport {
  session::ConsoleSide& side;
  ~StopReport() {
    side.stop();
    fmt::print(stderr, "console: safe stop: {}\n", side.stop_report());
  }
};

void print_figures(const std::array<session::HandFigures, 2>& fig) {
  fmt::print(
      "{:5s}  {:>7s}  {:>6s}  {:>6s}  {:>6s}  {:>6s}  {:>7s}  {:>7s}  {:>9s}  {:>9s}  {:>11s}\n",
      "hand", "samples", "valid", "arm", "wrist", "grasp", "engaged", "clutch", "path m",
      "est RMS mm", "grasp range");
  for (std::size_t a = 0; a < 2; ++a) {
    const session::HandFigures& f = fig[a];
    const double n = static_cast<double>(std::max<int64_t>(1, f.samples));
    fmt::print(
        "{:5s}  {:7d}  {:5.1f}%  {:5.1f}%  {:5.1f}%  {:5.1f}%  {:6.1f}%  {:7d}  {:9.3f}  "
        "{:10.3f}  {:.2f}…{:.2f}\n",
        a == 0 ? "right" : "left", f.samples, 100.0 * f.valid / n, 100.0 * f.arm_ok / n,
        100.0 * f.wrist_ok / n, 100.0 * f.grasp_ok / n, 100.0 * f.engaged / n, f.transitions,
        f.path_m, std::sqrt(f.est_err_sq / n) * 1e3, f.grasp_min, f.grasp_max);
  }
}

// The figures of the emulated link, the DDS link and the page; false when any shows a loss.
bool print_links(session::SimulatedConsoleRig& rig, ConsoleDdsLink* dds,
                 const std::array<session::HandFigures, 2>& fig, live::LiveUi* live,
                 const std::array<std::optional<session::PageClutch>, 2>& page) {
  bool ok = true;
  if (rig.emulated() != nullptr) {
    const sim::EmulatedLinkStats& s = rig.emulated()->link_stats();
    fmt::print(
        "link   PiPER frames {} sent / {} decoded, MF4005 replies {} / {}, grasp lines {} / "
        "{} parsed ({} garbage), pedal edges {}, short cycles {}, missed {}\n",
        s.arm_frames_sent, s.arm_frames_decoded, s.wrist_replies_sent, s.wrist_replies_decoded,
        s.grasp_lines, s.grasp_samples, s.grasp_garbage, s.pedal_edges,
        s.arm_short_cycles + s.wrist_short_cycles, s.missed());
    ok = ok && s.missed() == 0;
  }
  if (dds != nullptr) {
    for (std::size_t a = 0; a < 2; ++a) {
      const auto st = dds->follower[a]->stats();
      fmt::print(
          "dds    {}: {} master states published, follower_state {} received ({} dropped), "
          "longest silence {:.1f} ms, last state {}\n",
          a == 0 ? "right" : "left", fig[a].samples, dds->follower_received[a].load(), st.dropped,
          static_cast<double>(dds->follower_max_gap_ns[a].load()) * 1e-6,
          link::adapter_state_name(static_cast<link::AdapterState>(dds->follower_state[a].load())));
    }
    fmt::print("dds    write failures {}\n", dds->write_failures.load());
    ok = ok && dds->write_failures.load() == 0;
  }
  if (live != nullptr) {
    fmt::print("{}\n", live->summary_line());
    for (std::size_t a = 0; a < 2; ++a) {
      const session::PageHandStats& p = page[a]->stats();
      fmt::print(
          "page   {}: engage {}, release {}, disable {}, estop {}, engage refused (e-stopped) {}, "
          "pedal {}\n",
          a == 0 ? "right" : "left", p.engage, p.release, p.disable, p.estop, p.refused_estopped,
          page[a]->describe());
    }
  }
  return ok;
}

int run_console(const ConsoleRunOptions& o) {
  ConsoleRunConfig cfg = o.config;
  if (o.realtime) cfg.console.scheduler.pacing = sim::Pacing::kWallClock;
  const std::string source_dir = OPENMASTER_SOURCE_DIR;
  std::unique_ptr<live::LiveUi> live;
  if (!app::open_live_ui(o.ui, source_dir, "openmaster console", live)) return 2;
  session::SimulatedConsoleRig rig(o.devices, cfg.console, cfg.devices, cfg.piper_firmware,
                                   source_dir);
  session::OperatorTimeline timeline(
      rig.world(), session::plan_operator_segments(o.scenario, o.duration_s, o.seed,
                                                   cfg.operator_model, o.duration_s / 4.0));
  timeline.attach(rig.scheduler());  // first: it sets each tick's rig inputs
  rig.attach();
  // With --ui the page holds each hand's pedal through a PagePedal around the device's.
  const sim::ConsoleDevices dev = rig.devices();
  std::array<std::unique_ptr<session::PagePedal>, 2> page_pedal;
  std::array<std::optional<session::PageClutch>, 2> page;
  for (std::size_t a = 0; a < 2 && live; ++a) {
    page_pedal[a] = std::make_unique<session::PagePedal>(*dev.pedal[a]);
    page[a].emplace(*page_pedal[a]);
  }
  session::ConsoleSide side(
      session::leader_configs_for_rig({cfg.right, cfg.left}, rig.world(), cfg.calibration,
                                      cfg.console.grasp, cfg.operator_model.lever_travel_deg),
      source_dir, session::console_hand_devices(dev, {page_pedal[0].get(), page_pedal[1].get()}));
  std::signal(SIGINT, on_console_signal);
  std::signal(SIGTERM, on_console_signal);
  side.activate();
  const StopReport stop_report{side};  // from here on, every exit path stops the hands
  for (std::size_t a = 0; a < 2; ++a) {
    fmt::print("  {:5s}: arm {}, wrist {} / {}, grasp {}, pedal {}\n", a == 0 ? "right" : "left",
               dev.arm[a]->name(), dev.wrist[a][0]->name(), dev.wrist[a][1]->name(),
               dev.grasp[a]->name(), dev.pedal[a]->name());
  }
  for (int a = 0; a < 2 && rig.emulated() != nullptr; ++a) {
    const auto& fw = rig.emulated()->arm(a).firmware();
    fmt::print("  {:5s}: PiPER firmware S-V{}.{}-{} read over 0x4AF\n", a == 0 ? "right" : "left",
               fw.major, fw.minor, fw.build);
  }

  std::optional<session::SessionRecorder> rec;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    rec.emplace(fs::path(o.out) / "session.mcap", source_dir,
                record::StringMap{{"devices", devices::device_backend_name(o.devices)},
                                  {"command", "console"},
                                  {"scenario", session::scenario_name(o.scenario)},
                                  {"seed", std::to_string(o.seed)}},
                /*lossless=*/!o.realtime);
  }
  if (live) {
    live->accept_only({live::LiveCommandKind::kEngage, live::LiveCommandKind::kRelease,
                       live::LiveCommandKind::kDisable, live::LiveCommandKind::kEstop},
                      "the adapters and their scale are on the follower; hands-on input is "
                      "`openmaster sim --scenario hands-on`");
    rec->attach_live(live->server());  // before any producer (the cycle, DDS callbacks) runs
    live->start();
  }
  std::unique_ptr<ConsoleDdsLink> dds;
  if (o.dds) {
    dds = open_dds(cfg.dds, rec ? &*rec : nullptr, o.dds_wait_s);
    if (!dds) {
      fmt::print(stderr, "openmaster console: no follower matched within {} s\n", o.dds_wait_s);
      return 3;
    }
  }

  std::array<session::HandFigures, 2> fig{};
  std::array<session::ConsoleHandRecord, 2> hand_rec{session::ConsoleHandRecord(0),
                                                     session::ConsoleHandRecord(1)};
  int64_t missed_deadlines = 0, last_cycle = -1;
  timeline.start(rig.clock().now_ns());
  const int64_t t0 = rig.clock().now_ns();
  rig.scheduler().add_node("console", session::kConsolePeriodNs, [&](int64_t now) {
    if (last_cycle >= 0 && now - last_cycle != session::kConsolePeriodNs) ++missed_deadlines;
    last_cycle = now;
    live::LiveCommand cmd;
    while (live && live->poll(cmd)) {  // before the hands read their pedals
      for (std::size_t a = 0; a < 2; ++a) {
        if (live::for_hand(cmd.side, a)) (void)page[a]->apply(cmd.kind, now);
      }
    }
    side.cycle(now);
    for (std::size_t a = 0; a < 2; ++a) {
      const int h = static_cast<int>(a);
      const link::MasterState ms = side.master_state(h);
      if (dds) dds->publish(a, ms);
      const core::Vec3 truth = rig.world().X_WT(h).translation();
      fig[a].add(side.hand(h), &truth);
      if (rec) {
        hand_rec[a].record(*rec, rec->lane(0), side.hand(h), ms, now);
        hand_rec[a].record_truth(*rec, rec->lane(0), timeline.current().truth(h),
                                 timeline.label(), ms.seq, now);
      }
    }
    rig.account_cycle();
  });

  if (o.rt_priority > 0) core::set_realtime_priority("openmaster console", o.rt_priority);
  core::SteadyClock wall;
  const int64_t wall0 = wall.now_ns();
  // In 100 ms pieces, so SIGINT/SIGTERM end the session cleanly (hands stopped, outputs closed).
  const int64_t total = core::s_to_ns(o.duration_s);
  for (int64_t done = 0; done < total && !g_stop.load(); done += 100'000'000) {
    rig.scheduler().run_for(std::min<int64_t>(100'000'000, total - done));
  }
  const double wall_s = static_cast<double>(wall.now_ns() - wall0) * 1e-9;
  side.stop();
  const double sim_s = core::ns_to_s(rig.clock().now_ns() - t0);
  if (dds) dds->operating_state(link::CrtkState::kDisabled);
  fmt::print(
      "\nconsole: {:.1f} s simulated in {:.1f} s wall ({:.1f}x real time), {} devices, "
      "missed deadlines {}{}\n",
      sim_s, wall_s, wall_s > 0 ? sim_s / wall_s : 0.0, devices::device_backend_name(o.devices),
      missed_deadlines, g_stop.load() ? ", stopped by signal" : "");
  print_figures(fig);
  bool ok = print_links(rig, dds.get(), fig, live.get(), page) && missed_deadlines == 0;
  dds.reset();
  if (rec) {
    const record::RecorderStats st = rec->stop();
    fmt::print("record {} messages written, {} dropped: {}\n", st.written, st.dropped(),
               rec->path().string());
    ok = ok && st.dropped() == 0;
  }
  if (live) live->stop();
  return ok ? 0 : 1;
}

void setup(CLI::App& app) {
  struct Args {
    std::string devices = "emulated";
    std::string config;
    double duration_s = 30.0;
    std::string out;
    bool realtime = false;
    bool dump_config = false;
    std::string scenario = "procedure";
    uint64_t seed = 0;
    std::string transport = "none";
    double dds_wait_s = 0.0;
    int domain = -2;
    std::string ns;
    int rt_priority = 0;
    live::LiveUiOptions ui;
  };
  auto args = std::make_shared<Args>();
  app.add_option("--devices", args->devices,
                 "sim: simulated devices; emulated: real drivers against the protocol emulators")
      ->check(CLI::IsMember({"sim", "emulated"}))
      ->capture_default_str();
  app.add_option("--config", args->config, "YAML overrides (see --dump-config)");
  app.add_option("--duration", args->duration_s, "simulated seconds")->capture_default_str();
  app.add_option("--out", args->out, "record the session to DIR/session.mcap");
  app.add_flag("--realtime", args->realtime, "pace to wall clock (default: as fast as possible)");
  app.add_flag("--dump-config", args->dump_config, "print the effective configuration and exit");
  app.add_option("--scenario", args->scenario,
                 "operator script: procedure, or the `openmaster sim` bench/clutch segments")
      ->check(CLI::IsMember({"procedure", "bench", "clutch"}))
      ->capture_default_str();
  app.add_option("--seed", args->seed,
                 "seed of the simulated rig and operator (as `openmaster sim`; 0: config's)")
      ->capture_default_str();
  app.add_option("--transport", args->transport,
                 "none, or dds: publish MasterState + CRTK view, receive FollowerState")
      ->check(CLI::IsMember({"none", "dds"}))
      ->capture_default_str();
  app.add_option("--dds-wait", args->dds_wait_s,
                 "with dds: wait up to S s for a follower to match before starting (0: don't)");
  app.add_option("--domain", args->domain, "DDS domain (default: dds.domain_id / ROS_DOMAIN_ID)");
  app.add_option("--namespace", args->ns, "DDS topic namespace (default: dds.topic_namespace)");
  app.add_option("--rt-priority", args->rt_priority,
                 "SCHED_FIFO priority of the 200 Hz cycle and CycloneDDS's threads (0: off)")
      ->check(CLI::Range(0, 99));
  CLI::Option* ui = app::add_live_ui_options(app, args->ui);
  app.callback([args, ui] {
    app::finish_live_ui_options(ui, args->ui);
    ConsoleRunOptions o;
    o.devices = args->devices == "sim" ? devices::DeviceBackend::kSim : devices::DeviceBackend::kEmulated;
    o.duration_s = args->duration_s;
    o.out = args->out;
    o.realtime = args->realtime;
    core::apply_file(o.config.devices,
                     std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_emulated.yaml");
    if (!args->config.empty()) core::apply_file(o.config, args->config);
    (void)session::parse_scenario(args->scenario, o.scenario);  // checked by IsMember
    o.seed = args->seed;
    if (o.seed != 0) o.config.console.world.truth.seed = o.seed;
    o.dds = args->transport == "dds";
    // The other end (the follower) runs in real time: over DDS the console is always paced.
    if (o.dds) o.realtime = true;
    o.dds_wait_s = args->dds_wait_s;
    if (args->domain != -2) o.config.dds.domain_id = args->domain;
    if (!args->ns.empty()) o.config.dds.topic_namespace = args->ns;
    o.rt_priority = args->rt_priority;
    if (o.rt_priority > 0) o.config.dds.realtime_priority = o.rt_priority;
    o.ui = args->ui;
    if (o.ui.enabled) {
      o.realtime = true;  // a person watches: paced to the wall clock
      if (o.out.empty()) o.out = app::default_ui_out_dir("console").string();
    }
    if (args->dump_config) {
      fmt::print("{}", core::to_yaml(o.config));
      return;
    }
    if (!(o.duration_s > 0.0)) {
      fmt::print(stderr, "openmaster console: --duration must be > 0 s, got {}\n", o.duration_s);
      throw cli::ExitCode{2};
    }
    fmt::print("OpenMaster console: {} devices, {:.1f} s simulated, seeded operator model\n",
               args->devices, o.duration_s);
    const int code = run_console(o);
    if (code != 0) throw cli::ExitCode{code};
  });
}

const openmaster::cli::Registration reg{
    "console", "run both hands' 200 Hz console cycle on simulated or emulated devices", &setup};

}  // namespace
}  // namespace openmaster::cmd_console
