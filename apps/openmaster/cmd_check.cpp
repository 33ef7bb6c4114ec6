// `openmaster check`: opens every configured device without moving anything and prints a table
// with firmware/IDs, measured feedback rates, temperatures, errors and pass/fail per device.
//   openmaster check --config config/devices_hardware.yaml
//   openmaster check --devices emulated                 # starts the protocol emulators itself
//   openmaster check --devices emulated --stop wrist_left_q8   # that emulator is not started
// Exit code 0 when every device passes, 1 otherwise.

#include <fmt/core.h>

#include <string>
#include <vector>

#include "core/config.hpp"
#include "devices/device_check.hpp"
#include "openmaster/command.hpp"
#include "openmaster/envelope_check.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_check {
namespace {

void setup(CLI::App& app) {
  struct Options {
    std::string config;
    std::string devices = "config";
    std::vector<std::string> stop;
    double measure_s = 0.5;
  };
  auto opt = std::make_shared<Options>();
  app.add_option("--config", opt->config, "devices YAML (config/devices_*.yaml)");
  app.add_option("--devices", opt->devices, "config: as the file says; emulated: run the emulators")
      ->check(CLI::IsMember({"config", "emulated", "hardware"}));
  app.add_option("--stop", opt->stop, "emulated: device name(s) whose emulator is not started");
  app.add_option("--measure-s", opt->measure_s, "feedback sampling window per device, s");
  app.callback([opt] {
    using namespace openmaster;
    devices::DevicesConfig config;
    std::string source = "built-in defaults";
    std::vector<std::string> named_overrides;  // the file's `unsafe_overrides:`
    if (!opt->config.empty()) {
      core::apply_file(config, opt->config, &named_overrides);
      source = opt->config;
    } else if (opt->devices == "emulated") {
      core::apply_file(config,
                       std::string(OPENMASTER_SOURCE_DIR) + "/config/devices_emulated.yaml");
      source = "config/devices_emulated.yaml";
    }
    if (opt->devices == "emulated") config.backend = devices::DeviceBackend::kEmulated;
    if (opt->devices == "hardware") config.backend = devices::DeviceBackend::kHardware;
    // The limits the drivers are configured with (current clamps, watchdogs) before any opens.
    (void)app::enforce_envelope_or_exit(config, named_overrides, source, "openmaster check");
    devices::CheckOptions options;
    options.measure_s = opt->measure_s;
    options.stop = opt->stop;
    fmt::print("openmaster check: {} ({} backend)\n\n", source,
               config.backend == devices::DeviceBackend::kEmulated ? "emulated" : "hardware");
    const auto rows = devices::check_devices(config, options);
    fmt::print("{}", devices::format_check_table(rows));
    for (const auto& r : rows) {
      if (!r.pass) throw cli::ExitCode{1};
    }
  });
}

const openmaster::cli::Registration reg{
    "check", "open every configured device and report pass/fail", &setup};

}  // namespace
}  // namespace openmaster::cmd_check
