// `openmaster calibrate <step>`: the per-unit calibration procedures of the operator side
// (docs/calibration.md). Each step measures through the device interfaces, prints progress and a
// plain-language summary with the fit quality, and writes the leader config atomically (a
// temporary file renamed over the target), so an interrupted or aborted step leaves the previous
// configuration untouched.
//   openmaster calibrate wrist-current   --config config/leader_right.yaml --devices sim
//   openmaster calibrate wrist-kt        --config config/leader_right.yaml --out /tmp/r.yaml
//   openmaster calibrate wrist-breakaway --config config/leader_right.yaml --json
//   openmaster calibrate arm-gravity [--guided] | grasp | pedal ...
// Backends: sim (the simulated console's devices), emulated (the real drivers against the protocol
// emulators, plant = the same MuJoCo rig; --devices-config, default config/devices_emulated.yaml),
// hardware (the real drivers of the --side hand built from the console's device file
// --devices-config, on the wall clock; a person does the manual actions: each is prompted on the
// terminal with live readings and confirmed with Enter; Ctrl-C or end of input at a prompt, or a
// device fault, aborts and writes nothing; the arm and the wrist get zero torque / zero current
// and are deactivated, the PiPER disabled, on every exit).
// Exit codes: 0 done and written, 1 aborted (nothing written), 2 bad arguments / backend.

#include <fmt/core.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "calibration/arm_gravity.hpp"
#include "calibration/grasp_pedal.hpp"
#include "calibration/session.hpp"
#include "calibration/wrist.hpp"
#include "core/clock.hpp"
#include "core/config.hpp"
#include "core/realtime.hpp"
#include "devices/devices_config.hpp"
#include "devices/hardware_devices.hpp"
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
  int postures = 0;     // 0: the step's default (13 wrist postures, 8 arm postures)
  bool guided = false;  // arm-gravity: a person brings the arm to each posture
  std::string evdev;
  int rt_priority = 0;  // hardware: SCHED_FIFO priority of the step's loop (0: off)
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
      case Action::kGuideArm:
        rig_.guide_arm(req.target_rad);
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
    ao.guided = o.guided;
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

// Runs the step on the session and writes the result (nothing when it aborts: exit 1).
void run_and_write(calibration::Session& s, const Options& o, const leader::LeaderConfig& cfg,
                   const std::vector<std::string>& named_overrides) {
  leader::LeaderConfig out_cfg = cfg;
  std::string json;
  std::string summary;
  try {
    summary = run_step(s, o, out_cfg, json);
  } catch (const calibration::Aborted& e) {
    fmt::print(stderr, "{}\nThe configuration was not changed.\n", e.what());
    throw cli::ExitCode{1};
  }
  s.stop();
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

// ---- --devices hardware ----------------------------------------------------------------------

// The person at the console: each request is printed and confirmed with Enter, with the hand's
// live readings shown meanwhile. While it waits the session keeps running (the arm held, the
// wrist at zero current, every limit, device fault and the interrupt flag checked), so Ctrl-C
// or a fault at a prompt aborts the step; so does the end of input.
class TerminalOperator final : public calibration::Operator {
 public:
  void request(const calibration::Request& req) override {
    if (session == nullptr) throw std::logic_error("calibrate: terminal operator without session");
    fmt::print("\n>> {}\n   [Enter: done; Ctrl-C: abort, nothing is written]\n", req.text);
    std::fflush(stdout);
    guiding_ = req.action == calibration::Action::kGuideArm;
    target_ = req.target_rad;
    for (int n = 0;; ++n) {
      pollfd p{STDIN_FILENO, POLLIN, 0};
      if (::poll(&p, 1, 0) > 0) {
        char buf[256];
        const ssize_t r = ::read(STDIN_FILENO, buf, sizeof buf);
        if (r == 0 || (r < 0 && errno != EINTR && errno != EAGAIN)) {
          session->stop();
          throw calibration::Aborted("calibration aborted: end of input (stdin) at the prompt '" +
                                     req.text + "' (zero current and zero torque commanded)");
        }
        if (r > 0 && std::memchr(buf, '\n', static_cast<std::size_t>(r)) != nullptr) break;
      }
      session->step();
      if (n % 20 == 0) show_live();
    }
    fmt::print("\n");
    std::fflush(stdout);
  }
  calibration::Session* session = nullptr;

 private:
  void show_live() const {
    const calibration::Session& s = *session;
    std::string line = "   live:";
    if (s.rig().wrist[0] != nullptr) {
      const auto q = s.wrist_q();
      line += fmt::format(" wrist q7 {:+.3f} q8 {:+.3f} rad", q[0], q[1]);
    }
    if (s.has_arm()) {
      const auto& a = s.arm().q_rad;
      line += fmt::format(" | arm {:+.2f} {:+.2f} {:+.2f} {:+.2f} {:+.2f} {:+.2f} rad", a[0], a[1],
                          a[2], a[3], a[4], a[5]);
      if (guiding_) {  // how far the person still has to go, on the joint furthest off
        std::size_t worst = 0;
        for (std::size_t j = 1; j < 6; ++j) {
          if (std::abs(a[j] - target_[j]) > std::abs(a[worst] - target_[worst])) worst = j;
        }
        line += fmt::format(" | to target: J{} {:+.3f} rad", worst + 1, target_[worst] - a[worst]);
      }
    }
    devices::GraspSample g;
    if (s.rig().grasp != nullptr && s.rig().grasp->read(g) && g.stamp_ns >= 0) {
      line += fmt::format(" | grasp {:.2f} deg raw", g.angle_deg);
    }
    if (s.rig().pedal != nullptr) {
      line += fmt::format(" | pedal {}", s.rig().pedal->pressed() ? "down" : "up");
    }
    fmt::print("\r{}   ", line);
    std::fflush(stdout);
  }
  bool guiding_ = false;
  devices::ArmVector target_{};
};

// The step's devices of one hand, active for the step's lifetime. On every exit (done, abort,
// exception) each is deactivated in reverse order: the arm gets zero-torque frames and is disabled
// (0x471), the wrist axes zero current and a motor stop, then the grasp and the pedal.
class ActiveHand {
 public:
  ActiveHand(devices::HandHardware& h, bool arm_and_wrist, bool grasp, bool pedal) {
    std::vector<devices::Device*> want;
    if (arm_and_wrist) want = {h.wrist[0].get(), h.wrist[1].get(), h.arm.get()};
    if (grasp) want.push_back(h.grasp.get());
    if (pedal) want.push_back(h.pedal.get());
    for (devices::Device* d : want) {
      active_.push_back(d);  // first: a half-done activation is deactivated too
      try {
        d->activate();
      } catch (const std::exception& e) {
        throw std::runtime_error(std::string(d->name()) + ": " + e.what());
      }
    }
  }
  ~ActiveHand() {
    for (auto it = active_.rbegin(); it != active_.rend(); ++it) (*it)->deactivate();
  }
  ActiveHand(const ActiveHand&) = delete;
  ActiveHand& operator=(const ActiveHand&) = delete;

 private:
  std::vector<devices::Device*> active_;
};

// The --side hand of the console's device file (alone: the other hand's devices stay closed).
devices::DevicesConfig hardware_hand_config(const Options& o, leader::Side side) {
  if (o.devices_config.empty()) {
    fmt::print(stderr,
               "calibrate: --devices hardware needs --devices-config FILE (the console's device "
               "file, e.g. config/devices_hardware.yaml)\n");
    throw cli::ExitCode{2};
  }
  devices::DevicesConfig dc;
  std::vector<std::string> named;
  core::apply_file(dc, o.devices_config, &named);
  (void)app::enforce_envelope_or_exit(dc, named, o.devices_config, "calibrate");
  const std::string name = leader::side_name(side);
  const auto it = std::find_if(dc.hands.begin(), dc.hands.end(),
                               [&](const devices::HandDevicesConfig& h) { return h.side == name; });
  if (it == dc.hands.end()) {
    fmt::print(stderr, "calibrate: {} lists no {} hand (devices.hands[].side)\n", o.devices_config,
               name);
    throw cli::ExitCode{2};
  }
  devices::DevicesConfig one = dc;
  one.hands = {*it};
  one.hands[0].arm.disable_on_deactivate = true;  // the PiPER ends disabled on every exit
  return one;
}

void run_hardware(const Options& o, const leader::LeaderConfig& cfg,
                  const std::vector<std::string>& named_overrides) {
  const devices::DevicesConfig dc = hardware_hand_config(o, cfg.side);
  const bool uses_arm = o.step != "grasp" && o.step != "pedal";
  if (o.rt_priority > 0) core::set_realtime_priority("openmaster calibrate", o.rt_priority);
  core::SteadyClock clock;
  std::unique_ptr<devices::HardwareDevices> hw;
  try {
    hw = std::make_unique<devices::HardwareDevices>(dc, clock);
    for (const std::string& line : hw->preflight({})) fmt::print(stderr, "calibrate: {}\n", line);
  } catch (const std::exception& e) {
    fmt::print(stderr, "calibrate: refused before the step ({}): {}\n", o.devices_config, e.what());
    throw cli::ExitCode{1};
  }
  devices::HandHardware& h = hw->hand(0);
  TerminalOperator op;
  calibration::Rig r;
  if (uses_arm) {
    r.arm = h.arm.get();
    r.wrist = {h.wrist[0].get(), h.wrist[1].get()};
  }
  if (o.step == "grasp") r.grasp = h.grasp.get();
  if (o.step == "pedal") r.pedal = h.pedal.get();
  // The loop's timing, printed on every exit (a drive watchdog trips after 20–25 ms without a
  // cycle: the worst lateness tells a stalled host from a silent device).
  struct Timing {
    int64_t ticks = 0, worst_late_ns = 0;
    ~Timing() {
      fmt::print(stderr,
                 "calibrate: {} cycles at 200 Hz on the wall clock, worst lateness {:.2f} ms\n",
                 ticks, 1e-6 * static_cast<double>(worst_late_ns));
    }
  } timing;
  int64_t next_ns = clock.now_ns();
  r.tick = [&] {
    next_ns += static_cast<int64_t>(std::llround(r.period_s * 1e9));
    const int64_t now = clock.now_ns();
    ++timing.ticks;
    timing.worst_late_ns = std::max(timing.worst_late_ns, now - next_ns);
    if (now - next_ns > 50'000'000) next_ns = now;  // a stall: no burst of late ticks after it
    clock.sleep_until_ns(next_ns);
  };
  r.now_ns = [&clock] { return clock.now_ns(); };
  r.op = &op;
  r.cancel = &calibration::interrupt_flag();
  r.hardware = true;
  if (!o.quiet) {
    r.progress = [](const std::string& line) {
      if (line.rfind(">> ", 0) != 0) fmt::print(stderr, "{}\n", line);  // requests: the prompt
    };
  }
  calibration::install_sigint_handler();
  // The session (its model loaded, the hold target read) before anything is switched on: an
  // enabled arm without commands falls, and an MF4005 without them trips its reply watchdog.
  calibration::Session s(r, cfg, {}, std::string(OPENMASTER_SOURCE_DIR));
  op.session = &s;
  std::unique_ptr<ActiveHand> active;  // destroyed before the session: deactivation comes first
  try {
    active = std::make_unique<ActiveHand>(h, uses_arm, o.step == "grasp", o.step == "pedal");
  } catch (const std::exception& e) {
    fmt::print(stderr, "calibrate: refused before the step ({}): {}\n", o.devices_config, e.what());
    throw cli::ExitCode{1};
  }
  if (!o.quiet) {
    fmt::print(stderr, "calibrate {}: {} hand on the hardware of {} (wall clock, 200 Hz)\n", o.step,
               leader::side_name(cfg.side), o.devices_config);
  }
  run_and_write(s, o, cfg, named_overrides);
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
    run_hardware(o, cfg, named_overrides);
    return;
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
  run_and_write(s, o, cfg, named_overrides);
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
                 "emulated: drivers YAML (default config/devices_emulated.yaml); hardware: the "
                 "console's device file (required)");
  app.add_flag("--json", o->json, "print the result as JSON");
  app.add_flag("--quiet", o->quiet, "no progress output");
  app.add_option("--levels", o->levels_a, "wrist-current: commanded levels, A");
  app.add_option("--axis", o->axis, "wrist-kt: 7 or 8")->check(CLI::Range(7, 8));
  app.add_option("--load-g", o->load_g, "wrist-kt: known load, g");
  app.add_option("--lever-mm", o->lever_mm, "wrist-kt: lever arm of the load, mm");
  app.add_option("--ramp", o->ramp_a_per_s, "break-away current ramp, A/s");
  app.add_option("--repeats", o->repeats, "wrist-kt: break-away pairs per condition");
  app.add_option("--postures", o->postures, "wrist-breakaway / arm-gravity: number of postures");
  app.add_flag("--guided", o->guided,
               "arm-gravity: a person brings the arm to each shown posture and holds it still "
               "(operator-guided postures) instead of the console's PD moving it there");
  app.add_option("--evdev", o->evdev, "pedal: raw input device to read the key code from");
  app.add_option("--rt-priority", o->rt_priority,
                 "hardware: SCHED_FIFO priority of the step's 200 Hz loop (0: off)")
      ->check(CLI::Range(0, 99));
  app.callback([o] { run(*o); });
}

const openmaster::cli::Registration reg{
    "calibrate",
    "per-unit calibration steps (wrist current/K_t/break-away, arm gravity, grasp, pedal)", &setup};

}  // namespace
}  // namespace openmaster::cmd_calibrate
