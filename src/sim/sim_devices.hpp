#pragma once
// Simulated console devices on top of the LeaderWorld: they implement the same device
// interfaces (devices/*.hpp) as the hardware drivers, so controllers run unchanged; which
// backend is used is a config choice (`devices: sim`), never a code fork.
//
//   SimLeaderArm   — PiPER: read() = joint state of joints 1–6 (0.001° position resolution),
//                    effort = the drive's own torque estimate (the clamped command; the
//                    drive-side scale is invisible to it), write() = MIT command applied by the
//                    world at every physics step. Current/temperature are not modelled (0 A,
//                    ambient). Inactive: zero torque.
//   SimWristMotor  — MF4005: write_current() → WristMotorModel; read() reports the multi-turn
//                    angle (0.01°), speed (1 dps), delivered current (33/4096 A) and the case
//                    temperature (whole °C, truncated), quantised like the drive's reply.
//   SimGraspSensor — AS5600 on the lever shaft: sample() (called at 167 Hz by the scheduler)
//                    turns the rig's lever angle into a 12-bit shaft angle in [0, 360) deg,
//                    crossing the 0/360 seam when zero_deg is near it.
//   SimClutchPedal — poll_rig() (called every physics tick) turns the rig's pedal level into
//                    stamped edges (exact to the physics tick) in a lock-free queue.
// read()/write()/sample()/poll_rig() never allocate or block.

#include <array>
#include <memory>
#include <string>

#include "core/clock.hpp"
#include "core/spsc_ring.hpp"
#include "devices/clutch_pedal.hpp"
#include "devices/device.hpp"
#include "devices/grasp_sensor.hpp"
#include "devices/leader_arm.hpp"
#include "devices/wrist_motor.hpp"
#include "sim/leader_world.hpp"
#include "sim/scheduler.hpp"

namespace openmaster::sim {

// Lifecycle shared by the simulated devices (no hardware, so configure/activate cannot fail).
class SimLifecycle {
 public:
  void do_configure() { state_ = devices::DeviceState::kInactive; }
  void do_activate() {
    if (state_ == devices::DeviceState::kUnconfigured) {
      throw std::logic_error("sim device: activate() before configure()");
    }
    if (state_ != devices::DeviceState::kFault) state_ = devices::DeviceState::kActive;
  }
  void do_deactivate() noexcept {
    if (state_ == devices::DeviceState::kActive) state_ = devices::DeviceState::kInactive;
  }
  [[nodiscard]] bool active() const noexcept { return state_ == devices::DeviceState::kActive; }
  devices::DeviceState state_ = devices::DeviceState::kUnconfigured;
};

class SimLeaderArm final : public devices::LeaderArm {
 public:
  SimLeaderArm(LeaderWorld& world, int arm, const core::Clock& clock, std::string name);
  const char* name() const noexcept override { return name_.c_str(); }
  void configure() override { life_.do_configure(); }
  void activate() override;
  void deactivate() noexcept override;
  [[nodiscard]] devices::DeviceState state() const noexcept override { return life_.state_; }
  [[nodiscard]] devices::Fault fault() const noexcept override { return {}; }
  bool clear_fault() noexcept override { return true; }
  [[nodiscard]] bool read(devices::ArmFeedback& out) noexcept override;
  [[nodiscard]] bool write(const devices::MitCommand& command) noexcept override;

 private:
  LeaderWorld& world_;
  int arm_;
  const core::Clock& clock_;
  std::string name_;
  SimLifecycle life_;
};

class SimWristMotor final : public devices::WristMotor {
 public:
  SimWristMotor(LeaderWorld& world, int arm, int axis, const core::Clock& clock, std::string name);
  const char* name() const noexcept override { return name_.c_str(); }
  void configure() override { life_.do_configure(); }
  void activate() override { life_.do_activate(); }
  void deactivate() noexcept override;
  [[nodiscard]] devices::DeviceState state() const noexcept override { return life_.state_; }
  [[nodiscard]] devices::Fault fault() const noexcept override;
  bool clear_fault() noexcept override;
  [[nodiscard]] bool read(devices::WristFeedback& out) noexcept override;
  [[nodiscard]] bool write_current(double current_a) noexcept override;

 private:
  LeaderWorld& world_;
  int arm_, axis_;
  const core::Clock& clock_;
  std::string name_;
  SimLifecycle life_;
};

struct SimGraspConfig {
  double rate_hz = 167.0;                           // Hz, sample stream rate
  double counts_per_rev = 4096.0;                   // 12-bit sensor
  double sign = 1.0;                                // shaft angle per lever angle, ±1
  double gear_ratio = 1.0;                          // shaft turns per lever turn, 1
  std::array<double, 2> zero_deg = {350.0, 120.0};  // shaft angle at lever open (R, L), deg
  template <class V>
  void visit(V& v) {
    v("rate_hz", rate_hz);
    v("counts_per_rev", counts_per_rev);
    v("sign", sign);
    v("gear_ratio", gear_ratio);
    v("zero_deg", zero_deg);
  }
};

// What the AS5600 on `arm`'s grasp shaft reads for a lever angle: the shaft angle (zero, sign,
// gear) quantised to the sensor's counts and wrapped to [0, 360), deg.
double as5600_reading_deg(const SimGraspConfig& grasp, int arm, double lever_deg) noexcept;

class SimGraspSensor final : public devices::GraspSensor {
 public:
  SimGraspSensor(LeaderWorld& world, int arm, const SimGraspConfig& config, std::string name);
  const char* name() const noexcept override { return name_.c_str(); }
  void configure() override { life_.do_configure(); }
  void activate() override;
  void deactivate() noexcept override { life_.do_deactivate(); }
  [[nodiscard]] devices::DeviceState state() const noexcept override { return life_.state_; }
  [[nodiscard]] devices::Fault fault() const noexcept override { return {}; }
  bool clear_fault() noexcept override { return true; }
  [[nodiscard]] bool read(devices::GraspSample& out) noexcept override;
  // One sensor sample at now_ns (the 167 Hz node).
  void sample(int64_t now_ns) noexcept;

 private:
  LeaderWorld& world_;
  int arm_;
  SimGraspConfig config_;
  std::string name_;
  SimLifecycle life_;
  devices::GraspSample latest_;
};

class SimClutchPedal final : public devices::ClutchPedal {
 public:
  SimClutchPedal(LeaderWorld& world, int pedal, std::string name);
  const char* name() const noexcept override { return name_.c_str(); }
  void configure() override { life_.do_configure(); }
  void activate() override;
  void deactivate() noexcept override { life_.do_deactivate(); }
  [[nodiscard]] devices::DeviceState state() const noexcept override { return life_.state_; }
  [[nodiscard]] devices::Fault fault() const noexcept override { return {}; }
  bool clear_fault() noexcept override { return true; }
  [[nodiscard]] bool poll(devices::PedalEvent& out) noexcept override;
  [[nodiscard]] bool pressed() const noexcept override { return level_; }
  // Edge detection on the rig's pedal level at now_ns (every physics tick).
  void poll_rig(int64_t now_ns) noexcept;
  [[nodiscard]] uint64_t dropped() const { return events_.dropped(); }

 private:
  LeaderWorld& world_;
  int pedal_;
  std::string name_;
  SimLifecycle life_;
  bool level_ = false;
  core::SpscRing<devices::PedalEvent, 64> events_;
};

// The simulated console: world + every device, created from config.
struct SimConsoleConfig {
  devices::DeviceBackend devices = devices::DeviceBackend::kSim;  // only `sim` is built here
  SchedulerConfig scheduler;
  LeaderWorldConfig world;
  SimGraspConfig grasp;
  template <class V>
  void visit(V& v) {
    v.choice("devices", devices,
             {{"sim", devices::DeviceBackend::kSim},
              {"emulated", devices::DeviceBackend::kEmulated},
              {"hardware", devices::DeviceBackend::kHardware}});
    v("scheduler", scheduler);
    v("world", world);
    v("grasp", grasp);
  }
};

// Interface pointers a console application hands to its controllers (owned elsewhere).
struct ConsoleDevices {
  std::array<devices::LeaderArm*, kRigArms> arm{};
  std::array<std::array<devices::WristMotor*, kWristAxes>, kRigArms> wrist{};
  std::array<devices::GraspSensor*, kRigArms> grasp{};
  std::array<devices::ClutchPedal*, kRigArms> pedal{};
};

class SimConsole {
 public:
  // Throws core::ConfigError if config.devices is not `sim`, or on world errors.
  SimConsole(const SimConsoleConfig& config, core::SimClock& clock,
             const std::string& source_dir = ".");
  // Registers the physics and the device nodes (grasp at 167 Hz, pedal every tick) with the
  // scheduler, whose physics rate must equal the world's.
  void attach(LockstepScheduler& scheduler);
  // configure() + activate() on every device.
  void activate_all();

  [[nodiscard]] ConsoleDevices devices();
  LeaderWorld& world() { return *world_; }
  SimLeaderArm& arm(int a) { return *arms_[static_cast<std::size_t>(a)]; }
  SimWristMotor& wrist(int a, int axis) {
    return *wrists_[static_cast<std::size_t>(a)][static_cast<std::size_t>(axis)];
  }
  SimGraspSensor& grasp(int a) { return *grasps_[static_cast<std::size_t>(a)]; }
  SimClutchPedal& pedal(int a) { return *pedals_[static_cast<std::size_t>(a)]; }
  [[nodiscard]] const SimConsoleConfig& config() const { return config_; }

 private:
  SimConsoleConfig config_;
  std::unique_ptr<LeaderWorld> world_;
  std::array<std::unique_ptr<SimLeaderArm>, kRigArms> arms_;
  std::array<std::array<std::unique_ptr<SimWristMotor>, kWristAxes>, kRigArms> wrists_;
  std::array<std::unique_ptr<SimGraspSensor>, kRigArms> grasps_;
  std::array<std::unique_ptr<SimClutchPedal>, kRigArms> pedals_;
};

}  // namespace openmaster::sim
