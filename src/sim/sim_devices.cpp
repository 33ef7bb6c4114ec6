#include "sim/sim_devices.hpp"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "core/config.hpp"
#include "core/units.hpp"

namespace openmaster::sim {
namespace {

double quantise(double x, double lsb) { return lsb > 0.0 ? std::round(x / lsb) * lsb : x; }
constexpr double kPiperAngleLsbRad = 1.7453292519943295e-5;  // 0.001°
constexpr double kPiperSpeedLsbRadS = 1e-3;                  // rad/s
constexpr const char* kSide[kRigArms] = {"right", "left"};

}  // namespace

// ---- arm --------------------------------------------------------------------------------------

SimLeaderArm::SimLeaderArm(LeaderWorld& world, int arm, const core::Clock& clock, std::string name)
    : world_(world), arm_(arm), clock_(clock), name_(std::move(name)) {}

void SimLeaderArm::activate() {
  life_.do_activate();
  world_.set_mit_command(arm_, devices::MitCommand{});
  world_.set_drives_enabled(arm_, true);
}

void SimLeaderArm::deactivate() noexcept {
  world_.set_mit_command(arm_, devices::MitCommand{});
  world_.set_drives_enabled(arm_, false);
  life_.do_deactivate();
}

bool SimLeaderArm::read(devices::ArmFeedback& out) noexcept {
  if (!life_.active()) return false;
  const RigVector q = world_.q(arm_);
  const RigVector qd = world_.qd(arm_);
  const DriveOutput& drive = world_.drive_output(arm_);
  out.stamp_ns = clock_.now_ns();
  for (std::size_t j = 0; j < devices::kArmJoints; ++j) {
    out.q_rad[j] = quantise(q[j], kPiperAngleLsbRad);
    out.qd_rad_s[j] = quantise(qd[j], kPiperSpeedLsbRadS);
    out.effort_nm[j] = drive.tau_cmd_nm[j];
    out.current_a[j] = 0.0;
    out.temperature_c[j] = world_.config().wrist_motor.ambient_c;
  }
  out.status_bits = devices::arm_status::kEnabled;
  return true;
}

bool SimLeaderArm::write(const devices::MitCommand& command) noexcept {
  if (!life_.active()) return false;
  world_.set_mit_command(arm_, command);
  return true;
}

// ---- wrist ------------------------------------------------------------------------------------

SimWristMotor::SimWristMotor(LeaderWorld& world, int arm, int axis, const core::Clock& clock,
                             std::string name)
    : world_(world), arm_(arm), axis_(axis), clock_(clock), name_(std::move(name)) {}

void SimWristMotor::deactivate() noexcept {
  world_.wrist_motor(arm_, axis_).command(0.0);
  life_.do_deactivate();
}

devices::Fault SimWristMotor::fault() const noexcept {
  if (world_.wrist_motor(arm_, axis_).tripped()) return {8, "motor over-temperature"};
  return {};
}

bool SimWristMotor::clear_fault() noexcept {
  world_.wrist_motor(arm_, axis_).clear_trip();
  return !world_.wrist_motor(arm_, axis_).tripped();
}

bool SimWristMotor::read(devices::WristFeedback& out) noexcept {
  if (!life_.active()) return false;
  const WristMotorModel& m = world_.wrist_motor(arm_, axis_);
  const WristMotorConfig& c = m.config();
  const double sign = world_.config().truth.wrist_motor_sign[static_cast<std::size_t>(axis_)];
  const auto j = static_cast<std::size_t>(6 + axis_);
  out.stamp_ns = clock_.now_ns();
  out.angle_rad = quantise(sign * world_.q(arm_)[j], c.angle_lsb_rad);
  out.velocity_rad_s = quantise(sign * world_.qd(arm_)[j], c.speed_lsb_rad_s);
  out.current_a = quantise(m.delivered_a(), c.current_lsb_a);
  // The drive's int8 register holds whole degrees, truncated (like the wire encoding of the
  // MF4005 emulator): a report of 48 °C means the case has reached 48 °C.
  out.temperature_c = std::trunc(m.temperature_c());
  out.error_bits = m.tripped() ? uint8_t{1U << 3} : uint8_t{0};
  return true;
}

bool SimWristMotor::write_current(double current_a) noexcept {
  if (!life_.active()) return false;
  world_.wrist_motor(arm_, axis_).command(current_a);
  return true;
}

// ---- grasp ------------------------------------------------------------------------------------

SimGraspSensor::SimGraspSensor(LeaderWorld& world, int arm, const SimGraspConfig& config,
                               std::string name)
    : world_(world), arm_(arm), config_(config), name_(std::move(name)) {}

void SimGraspSensor::activate() {
  life_.do_activate();
  latest_ = devices::GraspSample{};
}

double as5600_reading_deg(const SimGraspConfig& g, int arm, double lever_deg) noexcept {
  const double shaft =
      g.zero_deg[static_cast<std::size_t>(arm)] + g.sign * g.gear_ratio * lever_deg;
  const double lsb = 360.0 / g.counts_per_rev;
  double counts = std::floor(std::fmod(shaft, 360.0) / lsb);
  if (counts < 0) counts += g.counts_per_rev;
  if (counts >= g.counts_per_rev) counts -= g.counts_per_rev;
  return counts * lsb;
}

void SimGraspSensor::sample(int64_t now_ns) noexcept {
  if (!life_.active()) return;
  latest_.stamp_ns = now_ns;
  latest_.angle_deg = as5600_reading_deg(config_, arm_, world_.grasp_lever_deg(arm_));
  ++latest_.count;
}

bool SimGraspSensor::read(devices::GraspSample& out) noexcept {
  if (!life_.active() || latest_.count == 0) return false;
  out = latest_;
  return true;
}

// ---- pedal ------------------------------------------------------------------------------------

SimClutchPedal::SimClutchPedal(LeaderWorld& world, int pedal, std::string name)
    : world_(world), pedal_(pedal), name_(std::move(name)) {}

void SimClutchPedal::activate() {
  life_.do_activate();
  level_ = world_.pedal(pedal_);
  devices::PedalEvent e;
  while (events_.try_pop(e)) {
  }
}

void SimClutchPedal::poll_rig(int64_t now_ns) noexcept {
  if (!life_.active()) return;
  const bool level = world_.pedal(pedal_);
  if (level == level_) return;
  level_ = level;
  (void)events_.try_push(devices::PedalEvent{now_ns, level});
}

bool SimClutchPedal::poll(devices::PedalEvent& out) noexcept {
  if (!life_.active()) return false;
  return events_.try_pop(out);
}

// ---- console ----------------------------------------------------------------------------------

SimConsole::SimConsole(const SimConsoleConfig& config, core::SimClock& clock,
                       const std::string& source_dir)
    : config_(config) {
  if (config.devices != devices::DeviceBackend::kSim) {
    throw core::ConfigError(
        std::string("sim console: key 'devices' must be 'sim' to build the simulated console, "
                    "got '") +
        devices::device_backend_name(config.devices) +
        "' (emulated and hardware devices are created by the device drivers)");
  }
  if (std::abs(config.scheduler.physics_rate_hz - config.world.physics_rate_hz) > 1e-9) {
    throw core::ConfigError("sim console: scheduler.physics_rate_hz (" +
                            std::to_string(config.scheduler.physics_rate_hz) +
                            ") must equal world.physics_rate_hz (" +
                            std::to_string(config.world.physics_rate_hz) + ")");
  }
  world_ = std::make_unique<LeaderWorld>(config.world, source_dir);
  for (int a = 0; a < kRigArms; ++a) {
    const auto i = static_cast<std::size_t>(a);
    const std::string side = kSide[a];
    arms_[i] = std::make_unique<SimLeaderArm>(*world_, a, clock, "sim_piper_" + side);
    for (int k = 0; k < kWristAxes; ++k) {
      wrists_[i][static_cast<std::size_t>(k)] = std::make_unique<SimWristMotor>(
          *world_, a, k, clock, "sim_mf4005_" + side + "_q" + std::to_string(7 + k));
    }
    grasps_[i] = std::make_unique<SimGraspSensor>(*world_, a, config.grasp, "sim_grasp_" + side);
    pedals_[i] = std::make_unique<SimClutchPedal>(*world_, a, "sim_pedal_" + side);
  }
}

void SimConsole::attach(LockstepScheduler& scheduler) {
  if (std::abs(1e9 / static_cast<double>(scheduler.physics_period_ns()) -
               config_.world.physics_rate_hz) > 1e-3) {
    throw std::invalid_argument("sim console: scheduler physics rate differs from the world's");
  }
  scheduler.set_physics([this](int64_t) { world_->step(); });
  const auto grasp_period = static_cast<int64_t>(std::llround(1e9 / config_.grasp.rate_hz));
  scheduler.add_node("sim_pedals", 0, [this](int64_t now) {
    for (auto& p : pedals_) p->poll_rig(now);
  });
  scheduler.add_node("sim_grasp", grasp_period, [this](int64_t now) {
    for (auto& g : grasps_) g->sample(now);
  });
}

void SimConsole::activate_all() {
  for (int a = 0; a < kRigArms; ++a) {
    const auto i = static_cast<std::size_t>(a);
    devices::Device* all[] = {arms_[i].get(), wrists_[i][0].get(), wrists_[i][1].get(),
                              grasps_[i].get(), pedals_[i].get()};
    for (devices::Device* d : all) {
      d->configure();
      d->activate();
    }
  }
}

ConsoleDevices SimConsole::devices() {
  ConsoleDevices out;
  for (std::size_t i = 0; i < kRigArms; ++i) {
    out.arm[i] = arms_[i].get();
    out.wrist[i] = {wrists_[i][0].get(), wrists_[i][1].get()};
    out.grasp[i] = grasps_[i].get();
    out.pedal[i] = pedals_[i].get();
  }
  return out;
}

}  // namespace openmaster::sim
