// `openmaster calibrate <step>`: the per-unit calibration procedures of the operator side
// (docs/calibration.md). Each step measures through the device interfaces, prints progress and a
// plain-language summary with the fit quality, and writes the leader config atomically (a
// temporary file renamed over the target), so an interrupted or aborted step leaves the previous
// configuration untouched.
//   openmaster calibrate wrist-current   --config config/leader_right.yaml --devices sim
//   openmaster calibrate wrist-kt        --config config/leader_right.yaml --out /tmp/r.yaml
//   openmaster calibrate wrist-breakaway --config config/leader_right.yaml --json
//   openmaster calibrate arm-gravity | grasp | pedal ...
// Backends: sim (the simulated console's devices), emulated (the real drivers against the protocol
// emulators, plant = the same MuJoCo rig; --devices-config, default config/devices_emulated.yaml);
// hardware is refused until the operator-guided steps are wired to real devices.
// Exit codes: 0 done and written, 1 aborted (nothing written), 2 bad arguments / backend.

#include <fmt/core.h>

#include <iostream>
#include <memory>
#include <string>

#include "calibration/arm_gravity.hpp"
#include "calibration/grasp_pedal.hpp"
#include "calibration/session.hpp"
#include "calibration/wrist.hpp"
#include "core/config.hpp"
#include "devices/devices_config.hpp"
#include "leader/config.hpp"
#include "openmaster/command.hpp"
#include "openmaster/envelope_check.hpp"
#include "sim/calibration_rig.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_calibrate {
namespace {

using namespace openmaster;

struct Options {
  std::string step;
  std::string config;
  std::string out;
  std::string devices = "sim";
  std::string side;
  std::string sim_config;
  std::string devices_config;
  bool json = false;
  bool quiet = false;
  // step parameters (defaults: the paper's procedure)
  std::vector<double> levels_a = {0.30, 0.70, 1.10, 1.50};
  int axis = 8;
  double load_g = 4.0;
  double lever_mm = 50.0;
  double ramp_a_per_s = 0.25;
  int repeats = 2;
  int postures = 0;  // 0: the step's default (13 wrist postures, 8 arm postures)
  std::string evdev;
};

// The calibration steps' manual actions, performed by the simulated person of the rig.
class RigOperator final : public calibration::Operator {
 public:
  explicit RigOperator(sim::CalibrationRig& rig) : rig_(rig) {}
  void request(const calibration::Request& req) override {
    using calibration::Action;
    switch (req.action) {
      case Action::kHoldWrist:
        rig_.hold_wrist();
        break;
      case Action::kReleaseAll:
        rig_.release_all();
        break;
      case Action::kAttachLoad:
        rig_.attach_load(req.axis, req.load_torque_nm);
        break;
      case Action::kRemoveLoad:
        rig_.remove_load();
        break;
      case Action::kGraspOpen:
        rig_.set_grasp_lever_deg(0.0);
        break;
      case Action::kGraspClosed:
        rig_.set_grasp_lever_deg(closed_lever_deg);
        break;
      case Action::kPressPedal:
        rig_.set_pedal(true);
        break;
      case Action::kReleasePedal:
        rig_.set_pedal(false);
        break;
    }
  }
  double closed_lever_deg = 19.53;  // lever travel of the simulated operator, deg

 private:
  sim::CalibrationRig& rig_;
};

std::string run_step(calibration::Session& s, const Options& o, leader::LeaderConfig& out_cfg,
                     std::string& json) {
  const std::string& st = o.step;
  if (st == "wrist-current") {
    calibration::WristCurrentOptions wo;
    wo.levels_a = o.levels_a;
    auto r = calibration::calibrate_wrist_current(s, wo);
    r.apply(out_cfg);
    json = r.json();
    return r.summary();
  }
  calibration::BreakawayOptions bo;
  bo.ramp_a_per_s = o.ramp_a_per_s;
  if (st == "wrist-kt") {
    calibration::WristKtOptions ko;
    ko.axis = o.axis - 7;
    ko.load_kg = 1e-3 * o.load_g;
    ko.lever_arm_m = 1e-3 * o.lever_mm;
    ko.repeats = o.repeats;
    ko.breakaway = bo;
    auto r = calibration::calibrate_wrist_kt(s, ko);
    r.apply(out_cfg);
    json = r.json();
    return r.summary();
  }
  if (st == "wrist-breakaway") {
    calibration::WristBreakawayOptions wo;
    wo.breakaway = bo;
    if (o.postures > 0) {
      auto all = calibration::default_wrist_postures();
      all.resize(std::min<std::size_t>(all.size(), static_cast<std::size_t>(o.postures)));
      wo.postures = all;
    }
    auto r = calibration::calibrate_wrist_breakaway(s, wo);
    r.apply(out_cfg);
    json = r.json();
    return r.summary();
  }
  if (st == "arm-gravity") {
    calibration::ArmGravityOptions ao;
    if (o.postures > 0) ao.postures = o.postures;
    auto r = calibration::calibrate_arm_gravity(s, ao);
    r.apply(out_cfg);
    json = r.json();
    return r.summary();
  }
  if (st == "grasp") {
    auto r = calibration::calibrate_grasp(s, {});
    r.apply(out_cfg);
    json = r.json();
    return r.summary();
  }
  if (st == "pedal") {
    calibration::PedalOptions po;
    po.evdev_path = o.evdev;
    auto r = calibration::calibrate_pedal(s, po);
    json = r.json();
    return r.summary();
  }
  throw std::invalid_argument("unknown step " + st);
}

void run(const Options& o) {
  std::vector<std::string> named_overrides;  // the file's `unsafe_overrides:`
  leader::LeaderConfig cfg = leader::load_leader_config(o.config, &named_overrides);
  (void)app::enforce_envelope_or_exit(cfg, named_overrides, o.config, "calibrate");
  if (!o.side.empty() && o.side != leader::side_name(cfg.side)) {
    fmt::print(stderr, "calibrate: --side {} but {} is the {} hand's config\n", o.side, o.config,
               leader::side_name(cfg.side));
    throw cli::ExitCode{2};
  }
  if (o.devices == "hardware") {
    fmt::print(stderr,
               "calibrate: --devices hardware is not wired into this command yet; the steps run on "
               "the device interfaces and are tested on the simulated console and the protocol "
               "emulators (use --devices sim or --devices emulated)\n");
    throw cli::ExitCode{2};
  }
  sim::SimConsoleConfig sc;
  if (!o.sim_config.empty()) core::apply_file(sc, o.sim_config);  // the simulated plant: no bounds
  const int arm = cfg.side == leader::Side::kRight ? sim::kArmRight : sim::kArmLeft;
  std::unique_ptr<sim::CalibrationRig> rig;
  std::string backend;
  if (o.devices == "emulated") {
    sim::EmulatedConsoleConfig ec;
    ec.console = sc;
    const std::string dc = o.devices_config.empty() ? std::string(OPENMASTER_SOURCE_DIR) +
                                                          "/config/devices_emulated.yaml"
                                                    : o.devices_config;
    std::vector<std::string> named_devices;
    core::apply_file(ec.devices, dc, &named_devices);
    (void)app::enforce_envelope_or_exit(ec.devices, named_devices, dc, "calibrate");
    rig = std::make_unique<sim::CalibrationRig>(ec, arm, std::string(OPENMASTER_SOURCE_DIR));
    backend = "real drivers against the protocol emulators (" + dc + ")";
  } else {
    rig = std::make_unique<sim::CalibrationRig>(sc, arm, std::string(OPENMASTER_SOURCE_DIR));
    backend = "simulated devices";
  }
  RigOperator op(*rig);
  calibration::Rig r;
  const sim::HandDevices h = rig->hand();
  r.arm = h.arm;
  r.wrist = h.wrist;
  r.grasp = h.grasp;
  r.pedal = h.pedal;
  r.tick = [&rig] { rig->tick(); };
  r.now_ns = [&rig] { return rig->now_ns(); };
  r.op = &op;
  r.cancel = &calibration::interrupt_flag();
  if (!o.quiet) r.progress = [](const std::string& line) { fmt::print(stderr, "{}\n", line); };
  calibration::install_sigint_handler();
  calibration::Session s(r, cfg, {}, std::string(OPENMASTER_SOURCE_DIR));
  if (!o.quiet) {
    fmt::print(stderr, "calibrate {}: {} hand, simulated console (seeded truth {}), {}\n", o.step,
               leader::side_name(cfg.side), sc.world.truth.seed, backend);
  }
  leader::LeaderConfig out_cfg = cfg;
  std::string json;
  std::string summary;
  try {
    summary = run_step(s, o, out_cfg, json);
  } catch (const calibration::Aborted& e) {
    fmt::print(stderr, "{}\nThe configuration was not changed.\n", e.what());
    throw cli::ExitCode{1};
  }
  const std::string out = o.out.empty() ? o.config : o.out;
  // The overrides stay with the file (it loads again as it was given).
  if (o.step != "pedal") {
    calibration::write_leader_config(out, out_cfg, session::overrides_yaml(named_overrides));
  }
  if (o.json) {
    fmt::print("{}\n", json);
  } else {
    fmt::print("{}", summary);
    if (o.step != "pedal") fmt::print("Written: {}\n", out);
  }
}

void setup(CLI::App& app) {
  auto o = std::make_shared<Options>();
  app.add_option("step", o->step,
                 "wrist-current | wrist-kt | wrist-breakaway | arm-gravity | grasp | pedal")
      ->required()
      ->check(CLI::IsMember(
          {"wrist-current", "wrist-kt", "wrist-breakaway", "arm-gravity", "grasp", "pedal"}));
  app.add_option("--config", o->config,
                 "leader config YAML of this hand (read; also the default --out)")
      ->required();
  app.add_option("--devices", o->devices, "sim | emulated | hardware")
      ->check(CLI::IsMember({"sim", "emulated", "hardware"}));
  app.add_option("--side", o->side, "right | left (must match the config)")
      ->check(CLI::IsMember({"right", "left"}));
  app.add_option("--out", o->out, "write the calibrated config here (default: --config)");
  app.add_option("--sim-config", o->sim_config,
                 "simulated console YAML (the rig of the sim and emulated backends)");
  app.add_option("--devices-config", o->devices_config,
                 "emulated: drivers YAML (default config/devices_emulated.yaml)");
  app.add_flag("--json", o->json, "print the result as JSON");
  app.add_flag("--quiet", o->quiet, "no progress output");
  app.add_option("--levels", o->levels_a, "wrist-current: commanded levels, A");
  app.add_option("--axis", o->axis, "wrist-kt: 7 or 8")->check(CLI::Range(7, 8));
  app.add_option("--load-g", o->load_g, "wrist-kt: known load, g");
  app.add_option("--lever-mm", o->lever_mm, "wrist-kt: lever arm of the load, mm");
  app.add_option("--ramp", o->ramp_a_per_s, "break-away current ramp, A/s");
  app.add_option("--repeats", o->repeats, "wrist-kt: break-away pairs per condition");
  app.add_option("--postures", o->postures, "wrist-breakaway / arm-gravity: number of postures");
  app.add_option("--evdev", o->evdev, "pedal: raw input device to read the key code from");
  app.callback([o] { run(*o); });
}

const openmaster::cli::Registration reg{
    "calibrate",
    "per-unit calibration steps (wrist current/K_t/break-away, arm gravity, grasp, pedal)", &setup};

}  // namespace
}  // namespace openmaster::cmd_calibrate
