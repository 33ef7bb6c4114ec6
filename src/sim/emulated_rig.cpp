#include "sim/emulated_rig.hpp"

#include <stdlib.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <thread>

#include "core/config.hpp"

namespace openmaster::sim {

namespace {

constexpr const char* kSide[kRigArms] = {"right", "left"};
constexpr int kArmFramesPerCycle = 10;  // 0x2A1 + 0x2A5–0x2A7 + 0x251–0x256 per 200 Hz slot

// PiPER drives → LeaderWorld arm.
class ArmPlant final : public devices::PiperPlant {
 public:
  ArmPlant(LeaderWorld& world, int arm) : world_(world), arm_(arm) {}
  void apply(const std::array<devices::piper::MitJointCommand, devices::kArmJoints>& command,
             const std::array<bool, devices::kArmJoints>& enabled, bool estop) noexcept override {
    bool any = false;
    world_.set_mit_command(arm_, rig_mit_command(command, enabled, estop, any));
    world_.set_drives_enabled(arm_, any);
  }
  void state(devices::ArmVector& q, devices::ArmVector& qd,
             devices::ArmVector& tau) const noexcept override {
    rig_arm_state(world_, arm_, q, qd, tau);
  }

 private:
  LeaderWorld& world_;
  int arm_;
};

// MF4005 drive → LeaderWorld wrist motor; `sign` maps the drive's direction to the rig's motor.
class WristPlant final : public devices::Mf4005Plant {
 public:
  WristPlant(LeaderWorld& world, int arm, int axis, double sign)
      : world_(world), arm_(arm), axis_(axis), sign_(sign) {}
  void command(double iq_a) noexcept override {
    world_.wrist_motor(arm_, axis_).command(sign_ * iq_a);
  }
  [[nodiscard]] devices::Mf4005PlantState state() const noexcept override {
    return rig_wrist_state(world_, arm_, axis_, sign_);
  }

 private:
  LeaderWorld& world_;
  int arm_, axis_;
  double sign_;
};

bool wait_for(const std::function<bool()>& done, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (int spin = 0;; ++spin) {
    if (done()) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    if (spin < 200) {
      std::this_thread::yield();
    } else {
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
  }
}

}  // namespace

devices::MitCommand rig_mit_command(
    const std::array<devices::piper::MitJointCommand, devices::kArmJoints>& command,
    const std::array<bool, devices::kArmJoints>& enabled, bool estop, bool& any) noexcept {
  devices::MitCommand c;
  any = false;
  for (std::size_t j = 0; j < devices::kArmJoints; ++j) {
    if (estop) {
      c.kd[j] = 2.0;  // brake: τ = −2·q̇
      any = true;
      continue;
    }
    if (!enabled[j]) continue;
    any = true;
    c.p_des_rad[j] = command[j].p_des_rad;
    c.v_des_rad_s[j] = command[j].v_des_rad_s;
    c.kp[j] = command[j].kp;
    c.kd[j] = command[j].kd;
    c.tau_ff_nm[j] = command[j].tau_ff_nm;
  }
  return c;
}

void rig_arm_state(const LeaderWorld& world, int arm, devices::ArmVector& q, devices::ArmVector& qd,
                   devices::ArmVector& tau) noexcept {
  const RigVector rq = world.q(arm);
  const RigVector rqd = world.qd(arm);
  const DriveOutput& d = world.drive_output(arm);
  for (std::size_t j = 0; j < devices::kArmJoints; ++j) {
    q[j] = rq[j];
    qd[j] = rqd[j];
    tau[j] = d.tau_cmd_nm[j];
  }
}

devices::Mf4005PlantState rig_wrist_state(const LeaderWorld& world, int arm, int axis,
                                          double sign) noexcept {
  const WristMotorModel& m = world.wrist_motor(arm, axis);
  const double s = sign * world.config().truth.wrist_motor_sign[static_cast<std::size_t>(axis)];
  const auto j = static_cast<std::size_t>(6 + axis);
  devices::Mf4005PlantState out;
  out.angle_rad = s * world.q(arm)[j];
  out.speed_rad_s = s * world.qd(arm)[j];
  out.current_a = sign * m.delivered_a();
  out.temperature_c = m.temperature_c();
  return out;
}

// Members in construction order; destroyed in reverse (drivers first, plants last).
struct EmulatedConsole::Hand {
  std::unique_ptr<ArmPlant> arm_plant;
  std::array<std::unique_ptr<WristPlant>, 2> wrist_plant;
  std::unique_ptr<devices::VirtualCanBus> arm_bus, wrist_bus;
  std::unique_ptr<devices::PiperEmulator> piper_emu;
  std::array<std::unique_ptr<devices::Mf4005Emulator>, 2> wrist_emu;
  std::unique_ptr<devices::GraspEmulator> grasp_emu;
  std::unique_ptr<devices::PedalEmulator> pedal_emu;
  std::unique_ptr<devices::VirtualCanEndpoint> arm_host;
  std::array<std::unique_ptr<devices::VirtualCanEndpoint>, 2> wrist_host;
  std::unique_ptr<devices::PiperArm> piper;
  std::array<std::unique_ptr<devices::Mf4005Motor>, 2> wrist;
  std::unique_ptr<devices::GraspSerial> grasp;
  std::unique_ptr<devices::EvdevPedal> pedal;
  bool pedal_level = false;
  // accounting
  uint64_t arm_frames_seen = 0;
  std::array<uint64_t, 2> wrist_replies_seen{};
  bool grasp_synced = false;
};

EmulatedConsole::Hand& EmulatedConsole::hand(int a) { return *hands_[idx(a)]; }
devices::PiperArm& EmulatedConsole::arm(int a) { return *hand(a).piper; }
devices::PiperEmulator& EmulatedConsole::arm_emulator(int a) { return *hand(a).piper_emu; }
devices::Mf4005Motor& EmulatedConsole::wrist(int a, int k) { return *hand(a).wrist[idx(k)]; }
devices::Mf4005Emulator& EmulatedConsole::wrist_emulator(int a, int k) {
  return *hand(a).wrist_emu[idx(k)];
}
devices::GraspSerial& EmulatedConsole::grasp(int a) { return *hand(a).grasp; }
devices::GraspEmulator& EmulatedConsole::grasp_emulator(int a) { return *hand(a).grasp_emu; }
devices::EvdevPedal& EmulatedConsole::pedal(int a) { return *hand(a).pedal; }

EmulatedConsole::EmulatedConsole(const EmulatedConsoleConfig& config, core::SimClock& clock,
                                 const std::string& source_dir)
    : config_(config), clock_(clock) {
  const SimConsoleConfig& sc = config_.console;
  if (std::abs(sc.scheduler.physics_rate_hz - sc.world.physics_rate_hz) > 1e-9) {
    throw core::ConfigError("emulated console: console.scheduler.physics_rate_hz (" +
                            std::to_string(sc.scheduler.physics_rate_hz) +
                            ") must equal console.world.physics_rate_hz (" +
                            std::to_string(sc.world.physics_rate_hz) + ")");
  }
  if (config_.devices.backend != devices::DeviceBackend::kEmulated) {
    throw core::ConfigError("emulated console: devices.backend must be 'emulated', got 'hardware'");
  }
  world_ = std::make_unique<LeaderWorld>(sc.world, source_dir);
  char tmpl[] = "/tmp/openmaster-console-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) {
    throw std::runtime_error("emulated console: mkdtemp /tmp/openmaster-console-XXXXXX failed");
  }
  dir_ = tmpl;
  const int64_t t0 = clock_.now_ns();
  for (int a = 0; a < kRigArms; ++a) {
    const std::string side = kSide[a];
    const devices::HandDevicesConfig* hc = nullptr;
    for (const auto& h : config_.devices.hands) {
      if (h.side == side) hc = &h;
    }
    if (hc == nullptr) {
      throw core::ConfigError("emulated console: devices.hands has no entry with side '" + side +
                              "' (both hands are emulated)");
    }
    auto h = std::make_unique<Hand>();
    h->arm_plant = std::make_unique<ArmPlant>(*world_, a);
    h->arm_bus = std::make_unique<devices::VirtualCanBus>(clock_, "vcan-arm-" + side);
    h->wrist_bus = std::make_unique<devices::VirtualCanBus>(clock_, "vcan-wrist-" + side);
    devices::PiperEmulatorConfig pc;
    pc.firmware = config_.piper_firmware;
    pc.variant = hc->arm.variant;
    h->piper_emu = std::make_unique<devices::PiperEmulator>(pc, *h->arm_bus, t0);
    h->piper_emu->set_plant(h->arm_plant.get());
    for (std::size_t k = 0; k < 2; ++k) {
      const devices::Mf4005Config& wc = hc->wrist[k];
      h->wrist_plant[k] = std::make_unique<WristPlant>(*world_, a, static_cast<int>(k), wc.sign);
      devices::Mf4005EmulatorConfig ec;
      ec.motor_id = wc.motor_id;
      ec.reply_id_base = wc.reply_id_base;
      ec.status_layout = wc.status_layout;
      ec.encoder_bits = wc.encoder_bits;
      h->wrist_emu[k] = std::make_unique<devices::Mf4005Emulator>(ec, *h->wrist_bus, t0);
      h->wrist_emu[k]->set_plant(h->wrist_plant[k].get());
    }
    devices::GraspSerialConfig gc = hc->grasp;
    gc.path = dir_ + "/grasp-" + side;
    devices::GraspEmulatorConfig gec;
    gec.link_path = gc.path;
    gec.rate_hz = sc.grasp.rate_hz;
    h->grasp_emu = std::make_unique<devices::GraspEmulator>(gec);
    h->pedal_emu =
        std::make_unique<devices::PedalEmulator>(static_cast<uint16_t>(hc->pedal.key_code));

    h->arm_host = h->arm_bus->open("host");
    h->piper = std::make_unique<devices::PiperArm>(hc->arm, *h->arm_host, clock_);
    for (std::size_t k = 0; k < 2; ++k) {
      h->wrist_host[k] = h->wrist_bus->open("host-" + hc->wrist[k].name);
      h->wrist[k] = std::make_unique<devices::Mf4005Motor>(hc->wrist[k], *h->wrist_host[k], clock_);
    }
    h->grasp = std::make_unique<devices::GraspSerial>(gc, clock_);
    devices::EvdevPedalConfig pdc = hc->pedal;
    h->pedal = std::make_unique<devices::EvdevPedal>(pdc, clock_, h->pedal_emu->take_read_fd());
    hands_[idx(a)] = std::move(h);
  }
}

EmulatedConsole::~EmulatedConsole() {
  for (auto& h : hands_) {
    if (!h) continue;
    h->grasp->deactivate();  // join the reader before its pty goes away
  }
  for (auto& h : hands_) h.reset();
  if (!dir_.empty()) ::rmdir(dir_.c_str());
}

void EmulatedConsole::attach(LockstepScheduler& scheduler) {
  if (std::abs(1e9 / static_cast<double>(scheduler.physics_period_ns()) -
               config_.console.world.physics_rate_hz) > 1e-3) {
    throw std::invalid_argument(
        "emulated console: scheduler physics rate differs from the world's");
  }
  scheduler.set_physics([this](int64_t) { world_->step(); });
  grasp_t0_ns_ = scheduler.now_ns();
  const auto grasp_period = static_cast<int64_t>(std::llround(1e9 / config_.console.grasp.rate_hz));
  scheduler.add_node("emulated_pedals", 0, [this](int64_t) { pedal_tick(); });
  scheduler.add_node("emulated_grasp", grasp_period, [this](int64_t now) { grasp_tick(now); });
  scheduler.add_node("emulated_can", 0, [this](int64_t now) { can_tick(now); });
}

void EmulatedConsole::pedal_tick() noexcept {
  for (int a = 0; a < kRigArms; ++a) {
    Hand& h = hand(a);
    const bool level = world_->pedal(a);
    if (level == h.pedal_level) continue;
    h.pedal_level = level;
    if (level) {
      h.pedal_emu->press();
    } else {
      h.pedal_emu->release();
    }
    ++stats_.pedal_edges;
  }
}

void EmulatedConsole::grasp_tick(int64_t now_ns) noexcept {
  const SimGraspConfig& g = config_.console.grasp;
  for (int a = 0; a < kRigArms; ++a) {
    Hand& h = hand(a);
    if (h.grasp->state() == devices::DeviceState::kUnconfigured ||
        h.grasp->state() == devices::DeviceState::kInactive) {
      continue;  // the driver is not reading yet
    }
    if (!h.grasp_synced) {
      // First sample after activation: the reader thread must have opened the port (it
      // flushes the input on open), otherwise the line would be lost.
      h.grasp_synced =
          wait_for([&h] { return h.grasp->connected(); }, config_.grasp_handshake_timeout_ms);
      if (!h.grasp_synced) {
        ++stats_.grasp_timeouts;
        continue;
      }
    }
    // The AS5600 reading of the lever (as SimGraspSensor::sample).
    const double reading = as5600_reading_deg(g, a, world_->grasp_lever_deg(a));
    const uint64_t before = h.grasp->stats().parser.samples;
    if (!h.grasp_emu->write_sample(reading, (now_ns - grasp_t0_ns_) / 1'000'000)) {
      ++stats_.grasp_timeouts;
      continue;
    }
    ++stats_.grasp_lines;
    if (!wait_for([&h, before] { return h.grasp->stats().parser.samples > before; },
                  config_.grasp_handshake_timeout_ms)) {
      ++stats_.grasp_timeouts;
    }
  }
}

void EmulatedConsole::can_tick(int64_t now_ns) noexcept {
  for (auto& h : hands_) {
    h->piper_emu->step(now_ns);
    for (auto& w : h->wrist_emu) w->step(now_ns);
  }
}

ConsoleDevices EmulatedConsole::devices() {
  ConsoleDevices out;
  for (int a = 0; a < kRigArms; ++a) {
    Hand& h = hand(a);
    out.arm[idx(a)] = h.piper.get();
    out.wrist[idx(a)] = {h.wrist[0].get(), h.wrist[1].get()};
    out.grasp[idx(a)] = h.grasp.get();
    out.pedal[idx(a)] = h.pedal.get();
  }
  return out;
}

void EmulatedConsole::account_cycle() noexcept {
  ++stats_.cycles;
  EmulatedLinkStats s = stats_;
  s.arm_frames_sent = s.arm_frames_decoded = s.arm_frames_bad = 0;
  s.wrist_replies_sent = s.wrist_replies_decoded = s.wrist_replies_bad = 0;
  s.can_overruns = 0;
  s.grasp_samples = s.grasp_garbage = 0;
  for (auto& hp : hands_) {
    Hand& h = *hp;
    const devices::PiperCounters& pc = h.piper->counters();
    const uint64_t pending = h.arm_host->pending();
    if (h.piper->state() == devices::DeviceState::kActive ||
        h.piper->state() == devices::DeviceState::kFault) {
      if (pc.frames - h.arm_frames_seen < kArmFramesPerCycle && h.arm_frames_seen > 0) {
        ++s.arm_short_cycles;
      }
    }
    h.arm_frames_seen = pc.frames;
    s.arm_frames_sent += h.piper_emu->counters().feedback_frames;
    s.arm_frames_decoded += pc.frames + pending;
    s.arm_frames_bad += pc.malformed;
    s.can_overruns += h.arm_host->stats().rx_overruns;
    for (std::size_t k = 0; k < 2; ++k) {
      const devices::Mf4005Counters& wc = h.wrist[k]->counters();
      if (h.wrist[k]->state() == devices::DeviceState::kActive &&
          wc.replies == h.wrist_replies_seen[k] && h.wrist_replies_seen[k] > 0) {
        ++s.wrist_short_cycles;
      }
      h.wrist_replies_seen[k] = wc.replies;
      s.wrist_replies_sent += h.wrist_emu[k]->counters().replies;
      s.wrist_replies_decoded += wc.replies + h.wrist_host[k]->pending();
      s.wrist_replies_bad += wc.malformed;  // `foreign`: other nodes' traffic, not ours
      s.can_overruns += h.wrist_host[k]->stats().rx_overruns;
    }
    const devices::GraspSerialStats gs = h.grasp->stats();
    s.grasp_samples += gs.parser.samples;
    s.grasp_garbage += gs.parser.garbage;
  }
  stats_ = s;
}

}  // namespace openmaster::sim
