// `openmaster emulate`: the devices of a whole console, emulated in this process for a console in
// another one — per hand the PiPER and the two MF4005 axes behind emulated SLCAN USB-CAN
// adapters on ptys, the grasp sensor's CSV stream on a pty, the pedal's input events on a FIFO.
// It writes the console's device file with every interface and path pointing at them, so the
// console runs unchanged, as on the hardware, against a process that talks like the hardware:
//   openmaster emulate --config config/devices_hardware.yaml --dir /tmp/om-devices &
//   openmaster check --config /tmp/om-devices/devices.yaml
// Runs until SIGINT/SIGTERM (or --duration); prints "emulate: ready …" once every device is up.

#include <fmt/core.h>
#include <signal.h>
#include <time.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>

#include "core/config.hpp"
#include "devices/devices_config.hpp"
#include "devices/emulator_console.hpp"
#include "openmaster/command.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_emulate {
namespace {

struct Options {
  std::string config = std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_hardware.yaml";
  std::string dir;
  std::string write_config;  // "" = <dir>/devices.yaml
  std::string firmware = "S-V1.8-8";
  double duration_s = 0.0;  // 0: until SIGINT/SIGTERM
};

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

  devices::ConsoleEmulatorOptions eo;
  eo.dir = o.dir;
  eo.piper.firmware = o.firmware;
  devices::ConsoleEmulator emu(config, eo);
  const std::string out = o.write_config.empty() ? o.dir + "/devices.yaml" : o.write_config;
  {
    std::ofstream f(out);
    f << "# Written by `openmaster emulate --config " << o.config
      << "`: the console's devices, emulated.\n"
      << core::to_yaml(emu.console_config());
    if (!f) throw std::runtime_error("emulate: cannot write " + out);
  }
  emu.start();
  fmt::print("emulate: {} hand(s) from {}\n", emu.hands(), o.config);
  for (const std::string& line : emu.device_lines()) fmt::print("  {}\n", line);
  fmt::print("emulate: ready (console config {})\n", out);
  std::fflush(stdout);

  int sig = 0;
  if (o.duration_s > 0) {
    timespec ts{};
    ts.tv_sec = static_cast<time_t>(o.duration_s);
    ts.tv_nsec = static_cast<long>((o.duration_s - static_cast<double>(ts.tv_sec)) * 1e9);
    sig = sigtimedwait(&stop_signals, nullptr, &ts);
  } else {
    while (sigwait(&stop_signals, &sig) != 0) {
    }
  }
  emu.stop();
  for (std::size_t h = 0; h < emu.hands(); ++h) {
    const auto a = emu.arm_adapter(h).stats();
    const auto w = emu.wrist_adapter(h).stats();
    fmt::print("emulate: hand {}: arm bus {} frames from the host, {} to it; wrist bus {} / {}\n",
               h, a.host_frames, a.bus_frames, w.host_frames, w.bus_frames);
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
  app.callback([o] { run(*o); });
}

const openmaster::cli::Registration reg{
    "emulate", "emulate a whole console's devices (SLCAN ptys, grasp pty, pedal FIFOs)", &setup};

}  // namespace
}  // namespace openmaster::cmd_emulate
