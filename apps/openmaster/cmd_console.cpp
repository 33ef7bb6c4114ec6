// `openmaster console`: the console process — both hands' operator-side cycle (session::
// ConsoleSide: arm Eq. 1, wrist law, grasp, clutch, master-state estimate) at 200 Hz.
//   openmaster console --devices sim        # simulated devices on the MuJoCo leader rig
//   openmaster console --devices emulated   # the real drivers against the protocol emulators
//                                           # (virtual CAN, pty, pipe) backed by the same rig
//   openmaster console --devices hardware --config DEVICES.yaml [--right R.yaml --left L.yaml]
//                                           # the real devices, a person at the handles
//                                           # (console_hardware.hpp)
// The hands are moved by the seeded operator timeline (--scenario procedure|bench|clutch, --seed:
// the same segments and seeds as `openmaster sim`). --out DIR records the session through the
// same channel mapping as `sim` (session/channels.hpp). With --transport dds each hand's
// MasterState and its CRTK view are published and the follower's FollowerState is received
// (counted, recorded, its longest silence reported); it then always runs paced to the wall clock.
// --console-id NAME is the identity its MasterState writers announce (USER_DATA
// "openmaster.console=NAME;"; default dds.identity, else the host name), which a follower binds
// to and may check against its allow-list. Each hand takes FollowerState from ONE follower writer
// (printed when bound: "console: right listens to follower ..."); another writer's samples are
// rejected and counted.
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
#include "openmaster/command.hpp"
#include "openmaster/console_hardware.hpp"
#include "openmaster/dds_ends.hpp"
#include "openmaster/envelope_check.hpp"
#include "openmaster/live_ui.hpp"
#include "session/console_session.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_console {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

std::atomic<bool> g_stop{false};
extern "C" void on_console_signal(int /*sig*/) { g_stop.store(true); }

// Everything `--config FILE` may set (every section optional): the session's and `dds`.
struct ConsoleRunConfig : session::ConsoleSessionConfig {
  link::DdsConfig dds;  // --transport dds
  template <class V>
  void visit(V& v) {
    session::ConsoleSessionConfig::visit(v);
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
  bool dds = false;         // --transport dds
  double dds_wait_s = 0.0;  // wait this long for a follower to match before starting
  int rt_priority = 0;      // SCHED_FIFO priority of the cycle and the DDS threads (0: off)
  live::LiveUiOptions ui;   // --ui
  ConsoleRunConfig config;
  std::vector<core::UnsafeOverride> unsafe_overrides;  // let through by the file's list
};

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
bool print_links(session::ConsoleSession& session, app::ConsoleDdsLink* dds, live::LiveUi* live) {
  bool ok = true;
  session::SimulatedConsoleRig& rig = session.rig();
  const std::array<session::HandFigures, 2>& fig = session.figures();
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
      uint64_t rejected = 0;
      std::size_t others = 0;
      {
        const std::lock_guard lock(dds->gate_mutex[a]);
        const link::SourceGate& g = dds->follower_gate[a];
        rejected = g.rejected_total();
        for (const link::WriterCount& c : g.writers()) {
          if (!(g.bound() && c.writer == g.bound_source().writer)) ++others;
        }
      }
      const std::string to = dds->listening_to(static_cast<int>(a));
      fmt::print(
          "dds    {}: listening to follower {}; {} follower_state from {} other writers rejected\n",
          a == 0 ? "right" : "left", to.empty() ? "(none)" : to, rejected, others);
    }
    fmt::print("dds    write failures {}\n", dds->write_failures.load());
    ok = ok && dds->write_failures.load() == 0;
  }
  if (live != nullptr) {
    fmt::print("{}\n", live->summary_line());
    for (std::size_t a = 0; a < 2; ++a) {
      const session::PageClutch& page = *session.page(static_cast<int>(a));
      const session::PageHandStats& p = page.stats();
      fmt::print(
          "page   {}: engage {}, release {}, disable {}, estop {}, engage refused (e-stopped) {}, "
          "pedal {}\n",
          a == 0 ? "right" : "left", p.engage, p.release, p.disable, p.estop, p.refused_estopped,
          page.describe());
    }
  }
  return ok;
}

int run_console(const ConsoleRunOptions& o) {
  const std::string source_dir = OPENMASTER_SOURCE_DIR;
  std::unique_ptr<live::LiveUi> live;
  if (!app::open_live_ui(o.ui, source_dir, "openmaster console", live)) return 2;
  session::ConsoleSession session({.devices = o.devices,
                                   .scenario = o.scenario,
                                   .seed = o.seed,
                                   .duration_s = o.duration_s,
                                   .realtime = o.realtime,
                                   .page_pedals = live != nullptr},
                                  o.config, source_dir);
  std::signal(SIGINT, on_console_signal);
  std::signal(SIGTERM, on_console_signal);
  session.activate();
  const StopReport stop_report{session.side()};  // from here on, every exit path stops the hands
  const sim::ConsoleDevices dev = session.rig().devices();
  for (std::size_t a = 0; a < 2; ++a) {
    fmt::print("  {:5s}: arm {}, wrist {} / {}, grasp {}, pedal {}\n", a == 0 ? "right" : "left",
               dev.arm[a]->name(), dev.wrist[a][0]->name(), dev.wrist[a][1]->name(),
               dev.grasp[a]->name(), dev.pedal[a]->name());
  }
  for (int a = 0; a < 2 && session.rig().emulated() != nullptr; ++a) {
    const auto& fw = session.rig().emulated()->arm(a).firmware();
    fmt::print("  {:5s}: PiPER firmware S-V{}.{}-{} read over 0x4AF\n", a == 0 ? "right" : "left",
               fw.major, fw.minor, fw.build);
  }
  std::fflush(stdout);  // the hands are on: say so now, whatever stdout is
  std::optional<session::SessionRecorder> rec;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    rec.emplace(
        fs::path(o.out) / "session.mcap", source_dir,
        record::StringMap{{"devices", devices::device_backend_name(o.devices)},
                          {"command", "console"},
                          {"scenario", session::scenario_name(o.scenario)},
                          {"seed", std::to_string(o.seed)},
                          {"unsafe_overrides", session::overrides_metadata(o.unsafe_overrides)}},
        /*lossless=*/!o.realtime);
    session.record_to(&*rec);
  }
  if (live) {
    live->accept_only({live::LiveCommandKind::kEngage, live::LiveCommandKind::kRelease,
                       live::LiveCommandKind::kDisable, live::LiveCommandKind::kEstop},
                      "the adapters and their scale are on the follower; hands-on input is "
                      "`openmaster sim --scenario hands-on`");
    rec->attach_live(live->server());  // before any producer (the cycle, DDS callbacks) runs
    live->start();
    session.attach_page(live.get());
  }
  std::unique_ptr<app::ConsoleDdsLink> dds;
  if (o.dds) {
    dds = app::open_console_dds(o.config.dds, rec ? &*rec : nullptr, o.dds_wait_s);
    if (!dds) {
      fmt::print(stderr, "openmaster console: no follower matched within {} s\n", o.dds_wait_s);
      return 3;
    }
    session.publish_to(dds.get());
  }
  if (o.rt_priority > 0) core::set_realtime_priority("openmaster console", o.rt_priority);
  session.run(g_stop);
  session.stop();
  if (dds) dds->operating_state(link::CrtkState::kDisabled);
  const double sim_s = session.simulated_s(), wall_s = session.wall_s();
  fmt::print(
      "\nconsole: {:.1f} s simulated in {:.1f} s wall ({:.1f}x real time), {} devices, "
      "missed deadlines {}{}\n",
      sim_s, wall_s, wall_s > 0 ? sim_s / wall_s : 0.0, devices::device_backend_name(o.devices),
      session.missed_deadlines(), g_stop.load() ? ", stopped by signal" : "");
  print_figures(session.figures());
  bool ok = print_links(session, dds.get(), live.get()) && session.missed_deadlines() == 0;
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
  std::string console_id;
  live::LiveUiOptions ui;
  // --devices hardware
  std::string right = std::string(OPENMASTER_SOURCE_DIR) + "/config/leader_right.yaml";
  std::string left = std::string(OPENMASTER_SOURCE_DIR) + "/config/leader_left.yaml";
  double ramp_s = 1.5;
  std::string expect_firmware = "S-V1.8-8";
  bool allow_firmware_mismatch = false;
  std::string commands;
  double inject_exception_after_s = 0.0;  // hardware fault injection, s (0: off)
};

// --devices hardware: the device file, the calibrated leader configs, the start and stop
// settings; every file is read and validated before any device opens.
void run_hardware(const Args& a, bool duration_given) {
  app::HardwareRunOptions o;
  const std::string devices_path =
      a.config.empty() ? std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_hardware.yaml"
                       : a.config;
  std::vector<std::string> named_devices, named_right, named_left;  // each file's overrides
  try {
    core::apply_file(o.config.devices, devices_path, &named_devices);
    if (o.config.devices.backend != devices::DeviceBackend::kHardware) {
      throw core::ConfigError(devices_path +
                              ": backend: the device file of --devices hardware must say hardware");
    }
    devices::validate_devices_config(o.config.devices);
    core::apply_file(o.config.right, a.right, &named_right);
    core::apply_file(o.config.left, a.left, &named_left);
  } catch (const std::exception& e) {
    fmt::print(stderr, "openmaster console: {}\n", e.what());
    throw cli::ExitCode{2};
  }
  o.config.ramp_s = a.ramp_s;
  o.config.preflight.expect_firmware = a.expect_firmware;
  o.config.preflight.allow_firmware_mismatch = a.allow_firmware_mismatch;
  o.unsafe_overrides = app::enforce_envelope_or_exit(
      o.config,
      app::prefixed_overrides(
          {{"devices", named_devices}, {"right", named_right}, {"left", named_left}}),
      devices_path + ", " + a.right + ", " + a.left, "openmaster console");
  o.duration_s = duration_given ? a.duration_s : 0.0;
  o.out = a.out;
  o.use_dds = a.transport == "dds";
  o.dds_wait_s = a.dds_wait_s;
  if (a.domain != -2) o.dds.domain_id = a.domain;
  if (!a.ns.empty()) o.dds.topic_namespace = a.ns;
  if (!a.console_id.empty()) o.dds.identity = a.console_id;
  o.rt_priority = a.rt_priority;
  if (o.rt_priority > 0) o.dds.realtime_priority = o.rt_priority;
  o.ui = a.ui;
  o.commands = a.commands;
  o.inject_exception_after_s = a.inject_exception_after_s;
  if (o.ui.enabled && o.out.empty()) o.out = app::default_ui_out_dir("console").string();
  if (a.dump_config) {
    fmt::print("{}", core::to_yaml(o.config));
    return;
  }
  if (o.duration_s < 0.0) {
    fmt::print(stderr, "openmaster console: --duration must be >= 0 s, got {}\n", o.duration_s);
    throw cli::ExitCode{2};
  }
  fmt::print("OpenMaster console: hardware devices from {}, {}\n",
             a.config.empty() ? "config/devices_hardware.yaml" : a.config,
             o.duration_s > 0 ? fmt::format("{:.1f} s", o.duration_s)
                              : std::string("until SIGINT/SIGTERM"));
  const int code = app::run_hardware_console(o);
  if (code != 0) throw cli::ExitCode{code};
}

void setup(CLI::App& app) {
  auto args = std::make_shared<Args>();
  app.add_option("--devices", args->devices,
                 "sim: simulated devices; emulated: real drivers against the protocol emulators; "
                 "hardware: the real devices of --config, a person at the handles")
      ->check(CLI::IsMember({"sim", "emulated", "hardware"}))
      ->capture_default_str();
  app.add_option("--config", args->config,
                 "YAML overrides (see --dump-config); with --devices hardware: the console's "
                 "device file (config/devices_hardware.yaml)");
  CLI::Option* duration =
      app.add_option("--duration", args->duration_s,
                     "simulated seconds (hardware: wall seconds, default until SIGINT/SIGTERM)")
          ->capture_default_str();
  app.add_option("--right", args->right, "hardware: the right hand's leader config (calibrated)")
      ->capture_default_str();
  app.add_option("--left", args->left, "hardware: the left hand's leader config (calibrated)")
      ->capture_default_str();
  app.add_option("--ramp", args->ramp_s,
                 "hardware: gravity compensation and wrist assistance ramp in over S s")
      ->capture_default_str();
  app.add_option("--expect-firmware", args->expect_firmware,
                 "hardware: the PiPER firmware this console was set up for (its MIT band is "
                 "checked; \"\" accepts any known band)")
      ->capture_default_str();
  app.add_flag("--allow-firmware-mismatch", args->allow_firmware_mismatch,
               "hardware: start although a PiPER reports another MIT band or an unknown version");
  app.add_option("--commands", args->commands,
                 "hardware: page commands as JSON lines from FILE (engage, release, disable, "
                 "estop)");
  app.add_option("--inject-exception-after", args->inject_exception_after_s,
                 "hardware, fault injection: the 200 Hz cycle throws S s after hands on, to "
                 "rehearse the exception exit path (safe stop, exit 1)")
      ->check(CLI::NonNegativeNumber);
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
  app.add_option("--console-id", args->console_id,
                 "identity announced by the MasterState writers (default: dds.identity, else the "
                 "host name)");
  app.add_option("--rt-priority", args->rt_priority,
                 "SCHED_FIFO priority of the 200 Hz cycle and CycloneDDS's threads (0: off)")
      ->check(CLI::Range(0, 99));
  CLI::Option* ui = app::add_live_ui_options(app, args->ui);
  app.callback([args, ui, duration] {
    app::finish_live_ui_options(ui, args->ui);
    if (args->devices == "hardware") {
      run_hardware(*args, duration->count() > 0);
      return;
    }
    ConsoleRunOptions o;
    o.devices =
        args->devices == "sim" ? devices::DeviceBackend::kSim : devices::DeviceBackend::kEmulated;
    o.duration_s = args->duration_s;
    o.out = args->out;
    o.realtime = args->realtime;
    core::apply_file(o.config.devices,
                     std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_emulated.yaml");
    std::vector<std::string> named_overrides;  // the file's `unsafe_overrides:`
    if (!args->config.empty()) core::apply_file(o.config, args->config, &named_overrides);
    (void)session::parse_scenario(args->scenario, o.scenario);  // checked by IsMember
    o.seed = args->seed;
    if (o.seed != 0) o.config.console.world.truth.seed = o.seed;
    o.dds = args->transport == "dds";
    // The other end (the follower) runs in real time: over DDS the console is always paced.
    if (o.dds) o.realtime = true;
    o.dds_wait_s = args->dds_wait_s;
    if (args->domain != -2) o.config.dds.domain_id = args->domain;
    if (!args->ns.empty()) o.config.dds.topic_namespace = args->ns;
    if (!args->console_id.empty()) o.config.dds.identity = args->console_id;
    o.rt_priority = args->rt_priority;
    if (o.rt_priority > 0) o.config.dds.realtime_priority = o.rt_priority;
    o.ui = args->ui;
    if (o.ui.enabled) {
      o.realtime = true;  // a person watches: paced to the wall clock
      if (o.out.empty()) o.out = app::default_ui_out_dir("console").string();
    }
    o.unsafe_overrides = app::enforce_envelope_or_exit(o.config, named_overrides, args->config,
                                                       "openmaster console");
    if (args->dump_config) {
      fmt::print("{}{}", core::to_yaml(o.config), session::overrides_yaml(named_overrides));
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
