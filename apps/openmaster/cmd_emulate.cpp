// `openmaster emulate`: the devices of a whole console, emulated in this process for a console in
// another one — per hand the PiPER and the two MF4005 axes behind emulated SLCAN USB-CAN
// adapters on ptys, the grasp sensor's CSV stream on a pty, the pedal's input events on a FIFO.
// It writes the console's device file with every interface and path pointing at them, so the
// console runs unchanged, as on the hardware, against a process that talks like the hardware:
//   openmaster emulate --config config/devices_hardware.yaml --dir /tmp/om-devices &
//   openmaster check --config /tmp/om-devices/devices.yaml
// Runs until SIGINT/SIGTERM (or --duration); prints "emulate: ready …" once every device is up.
//
// --rig puts the MuJoCo leader rig of `console --devices emulated` behind the devices, moved by
// its simulated operator (--scenario, --seed: the same script as that mode; it starts when the
// console has switched both arms on), and writes DIR/leader_right.yaml and DIR/leader_left.yaml —
// the rig's own parameters, as a calibration of this unit would find them — for the console's
// --right/--left. --truth FILE logs every physics step's true tool points on the wall clock.
//   openmaster emulate --rig --scenario bench --seed 5 --dir /tmp/om --truth /tmp/om/truth.csv &
//   openmaster console --devices hardware --config /tmp/om/devices.yaml
//       --right /tmp/om/leader_right.yaml --left /tmp/om/leader_left.yaml --duration 60

#include <fmt/core.h>
#include <signal.h>
#include <time.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>

#include "core/config.hpp"
#include "core/realtime.hpp"
#include "devices/devices_config.hpp"
#include "devices/emulator_console.hpp"
#include "openmaster/command.hpp"
#include "session/rig_emulator.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_emulate {
namespace {

struct Options {
  std::string config = std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_hardware.yaml";
  std::string dir;
  std::string write_config;  // "" = <dir>/devices.yaml
  std::string firmware = "S-V1.8-8";
  double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
  bool rig = false;
  std::string scenario = "procedure";
  uint64_t seed = 0;
  std::string truth;
  std::string operator_commands;
  int arm_truth_postures = 8;  // the posture count arm_truth.yaml is computed for
  int rt_priority = 0;         // SCHED_FIFO of every emulator thread (0: off)
};

void write_file(const std::string& path, const std::string& what, const std::string& text) {
  std::ofstream f(path);
  f << "# Written by `openmaster emulate`: " << what << "\n" << text;
  if (!f) throw std::runtime_error("emulate: cannot write " + path);
}

// Waits for SIGINT/SIGTERM or the duration; returns the signal (0: the duration elapsed).
int wait_for_stop(const sigset_t& stop_signals, double duration_s) {
  int sig = 0;
  if (duration_s > 0) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(duration_s);
    ts.tv_nsec = static_cast<long>((duration_s - static_cast<double>(ts.tv_sec)) * 1e9);
    sig = sigtimedwait(&stop_signals, nullptr, &ts);
  } else {
    while (sigwait(&stop_signals, &sig) != 0) {
    }
  }
  return sig > 0 ? sig : 0;
}

void print_bus_stats(devices::ConsoleEmulator& emu) {
  for (std::size_t h = 0; h < emu.hands(); ++h) {
    const auto a = emu.arm_adapter(h).stats();
    const auto w = emu.wrist_adapter(h).stats();
    fmt::print(
        "emulate: hand {}: arm bus {} frames from the host, {} to it ({} PiPER feedback frames "
        "sent); wrist bus {} / {}\n",
        h, a.host_frames, a.bus_frames, emu.piper(h).counters().feedback_frames, w.host_frames,
        w.bus_frames);
    devices::PiperEmulator& p = emu.piper(h);
    int enabled = 0;
    for (int j = 0; j < 6; ++j) enabled += p.enabled(j) ? 1 : 0;
    fmt::print(
        "emulate: hand {} at the end: PiPER drives enabled {}/6, MIT {}, e-stop {}; wrist "
        "motor-off "
        "commands {} / {}\n",
        h, enabled, p.mit_active() ? "active" : "inactive", p.estopped() ? "engaged" : "released",
        emu.wrist(h, 0).counters().motor_off, emu.wrist(h, 1).counters().motor_off);
  }
}

void run(const Options& o) {
  devices::DevicesConfig config = core::load_file<devices::DevicesConfig>(o.config);
  devices::validate_devices_config(config);
  // The signals are taken by sigwait below only: blocked before any emulator thread starts, so
  // every thread inherits the mask.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  // Hardware does not stall when the host is busy: with --rt-priority every emulator thread
  // (they inherit this thread's policy) runs at SCHED_FIFO.
  if (o.rt_priority > 0) core::set_realtime_priority("openmaster emulate", o.rt_priority);
  std::unique_ptr<devices::ConsoleEmulator> plain;
  std::unique_ptr<session::RigEmulator> rig;
  devices::ConsoleEmulator* emu = nullptr;
  if (o.rig) {
    session::ConsoleSessionConfig sc;
    sc.devices = config;
    sc.piper_firmware = o.firmware;
    if (o.seed != 0) sc.console.world.truth.seed = o.seed;  // as `console --seed`
    session::RigEmulatorOptions ro;
    ro.dir = o.dir;
    if (!session::parse_scenario(o.scenario, ro.scenario)) {
      throw std::invalid_argument("emulate: unknown --scenario " + o.scenario);
    }
    if (ro.scenario == session::Scenario::kPractice) {
      throw std::invalid_argument(
          "emulate: --scenario practice needs the practice scene's truth, which only `sim` has "
          "(drive a practice follower from this console with hands-on instead)");
    }
    ro.seed = o.seed;
    ro.duration_s = o.duration_s > 0 ? o.duration_s : 600.0;
    ro.truth_path = o.truth;
    ro.operator_commands = o.operator_commands;
    rig = std::make_unique<session::RigEmulator>(sc, ro, OPENMASTER_SOURCE_DIR);
    emu = &rig->devices();
    for (std::size_t a = 0; a < 2; ++a) {
      const char* side = a == 0 ? "right" : "left";
      write_file(o.dir + "/leader_" + side + ".yaml",
                 std::string("the ") + side + " hand's leader config of the emulated rig",
                 core::to_yaml(rig->leader_configs()[a]));
    }
    write_file(o.dir + "/wrist_truth.yaml", "the emulated rig's true wrist parameters",
               rig->wrist_truth_yaml());
    write_file(o.dir + "/arm_truth.yaml",
               fmt::format("the Eq. 1 S_g, tau_b over the postures of `calibrate arm-gravity` "
                           "({} postures)",
                           o.arm_truth_postures),
               rig->arm_truth_yaml(o.arm_truth_postures));
  } else {
    if (!o.operator_commands.empty()) {
      throw std::invalid_argument("emulate: --operator-commands needs --rig");
    }
    devices::ConsoleEmulatorOptions eo;
    eo.dir = o.dir;
    eo.piper.firmware = o.firmware;
    plain = std::make_unique<devices::ConsoleEmulator>(config, eo);
    emu = plain.get();
  }
  const std::string out = o.write_config.empty() ? o.dir + "/devices.yaml" : o.write_config;
  write_file(out, "the console's devices, emulated (from " + o.config + ")",
             core::to_yaml(emu->console_config()));
  if (rig) {
    rig->start();
  } else {
    emu->start();
  }
  fmt::print("emulate: {} hand(s) from {}{}\n", emu->hands(), o.config,
             o.rig ? fmt::format(", on the MuJoCo rig moved by the {} operator (seed {})",
                                 o.scenario, o.seed)
                   : "");
  for (const std::string& line : emu->device_lines()) fmt::print("  {}\n", line);
  fmt::print("emulate: ready (console config {})\n", out);
  std::fflush(stdout);

  const int sig = wait_for_stop(stop_signals, o.duration_s);
  if (rig) {
    rig->stop();
  } else {
    emu->stop();
  }
  print_bus_stats(*emu);
  if (rig) {
    fmt::print("emulate: rig {} physics steps, longest gap between emulator cycles {:.2f} ms\n",
               rig->steps(), 1e-6 * static_cast<double>(rig->worst_cycle_gap_ns()));
  }
  fmt::print("emulate: stopped ({})\n", sig > 0 ? strsignal(sig) : "duration elapsed");
}

void setup(CLI::App& app) {
  auto o = std::make_shared<Options>();
  app.add_option("--config", o->config, "the console's device file (config/devices_hardware.yaml)");
  app.add_option("--dir", o->dir, "directory for the emulated device nodes (created)")->required();
  app.add_option("--write-config", o->write_config,
                 "where to write the console's device file (default DIR/devices.yaml)");
  app.add_option("--firmware", o->firmware, "firmware the emulated PiPERs report (S-V1.x-y)");
  app.add_option("--duration", o->duration_s, "seconds to run (0: until SIGINT/SIGTERM)");
  app.add_flag("--rig", o->rig,
               "the MuJoCo leader rig and its simulated operator behind the devices");
  app.add_option("--scenario", o->scenario, "with --rig: the operator's script")
      ->check(CLI::IsMember({"procedure", "bench", "clutch", "hands-on"}))
      ->capture_default_str();
  app.add_option("--seed", o->seed, "with --rig: seed of the rig and the operator (as console)");
  app.add_option("--truth", o->truth, "with --rig: log the true tool points to this CSV file");
  app.add_option("--operator-commands", o->operator_commands,
                 "with --rig: the person acts on the JSON lines appended to this file (hold, "
                 "release, load, unload, grasp, pedal, guide; docs/hardware.md) instead of a "
                 "script");
  app.add_option("--arm-truth-postures", o->arm_truth_postures,
                 "with --rig: DIR/arm_truth.yaml is for `calibrate arm-gravity --postures N`")
      ->check(CLI::Range(3, 64));
  app.add_option("--rt-priority", o->rt_priority,
                 "SCHED_FIFO priority of every emulator thread (0: off)")
      ->check(CLI::Range(0, 99));
  app.callback([o] { run(*o); });
}

const openmaster::cli::Registration reg{
    "emulate", "emulate a whole console's devices (SLCAN ptys, grasp pty, pedal FIFOs)", &setup};

}  // namespace
}  // namespace openmaster::cmd_emulate
