#include "session/rig_emulator.hpp"

#include <fmt/core.h>

#include <cmath>
#include <stdexcept>

#include "core/config.hpp"
#include "sim/emulated_rig.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::session {

namespace {

constexpr std::size_t kHands = 2;

int arm_of(const std::string& side) {
  if (side == "right") return 0;
  if (side == "left") return 1;
  throw core::ConfigError("emulate --rig: devices.hands side '" + side +
                          "' (the rig has a right and a left arm)");
}

}  // namespace

// The mailboxes between the adapters' threads and the emulator thread: the drives' commands in,
// the last stepped state out. Every member is guarded by RigEmulator::mutex_.
struct RigEmulator::Plants {
  struct Arm final : devices::PiperPlant {
    std::mutex* mutex = nullptr;
    devices::MitCommand command;
    bool enabled = false;
    devices::ArmVector q{}, qd{}, tau{};
    void apply(const std::array<devices::piper::MitJointCommand, devices::kArmJoints>& c,
               const std::array<bool, devices::kArmJoints>& on, bool estop) noexcept override {
      const std::lock_guard lock(*mutex);
      command = sim::rig_mit_command(c, on, estop, enabled);
    }
    void state(devices::ArmVector& q_out, devices::ArmVector& qd_out,
               devices::ArmVector& tau_out) const noexcept override {
      const std::lock_guard lock(*mutex);
      q_out = q;
      qd_out = qd;
      tau_out = tau;
    }
  };
  struct Wrist final : devices::Mf4005Plant {
    std::mutex* mutex = nullptr;
    double sign = 1.0;  // the driver's direction on the rig's motor
    double iq_a = 0.0;
    devices::Mf4005PlantState last;
    void command(double iq) noexcept override {
      const std::lock_guard lock(*mutex);
      iq_a = iq;
    }
    [[nodiscard]] devices::Mf4005PlantState state() const noexcept override {
      const std::lock_guard lock(*mutex);
      return last;
    }
  };
  std::array<Arm, kHands> arm;
  std::array<std::array<Wrist, 2>, kHands> wrist;
  std::array<std::size_t, kHands> emu_hand{};  // the ConsoleEmulator's index of rig arm a
};

RigEmulator::RigEmulator(const ConsoleSessionConfig& config, RigEmulatorOptions options,
                         const std::string& source_dir)
    : config_(config), options_(std::move(options)), plants_(std::make_unique<Plants>()) {
  devices::validate_devices_config(config_.devices);
  if (config_.devices.hands.size() != kHands) {
    throw core::ConfigError("emulate --rig: the device file must list both hands");
  }
  if (!(config_.console.world.physics_rate_hz > 0.0)) {
    throw core::ConfigError("emulate --rig: console.world.physics_rate_hz must be > 0");
  }
  period_ns_ = static_cast<int64_t>(std::llround(1e9 / config_.console.world.physics_rate_hz));
  world_ = std::make_unique<sim::LeaderWorld>(config_.console.world, source_dir);
  timeline_ = std::make_unique<OperatorTimeline>(
      *world_, plan_operator_segments(options_.scenario, options_.duration_s, options_.seed,
                                      config_.operator_model, options_.duration_s / 4.0));
  leader_ = leader_configs_for_rig({config_.right, config_.left}, *world_, ArmCalibration::kOracle,
                                   config_.console.grasp, config_.operator_model.lever_travel_deg);
  for (std::size_t i = 0; i < kHands; ++i) {
    const devices::HandDevicesConfig& hc = config_.devices.hands[i];
    const auto a = static_cast<std::size_t>(arm_of(hc.side));
    plants_->emu_hand[a] = i;
    plants_->arm[a].mutex = &mutex_;
    for (std::size_t k = 0; k < 2; ++k) {
      plants_->wrist[a][k].mutex = &mutex_;
      plants_->wrist[a][k].sign = hc.wrist[k].sign;
    }
  }
  if (plants_->emu_hand[0] == plants_->emu_hand[1]) {
    throw core::ConfigError("emulate --rig: the device file lists one side twice");
  }
  tick(-1);  // the resting state, for the first feedback frames
  devices::ConsoleEmulatorOptions eo;
  eo.dir = options_.dir;
  eo.piper.firmware = config_.piper_firmware;
  eo.grasp_rate_hz = config_.console.grasp.rate_hz;
  eo.on_tick = [this](int64_t now) { tick(now); };
  emu_ = std::make_unique<devices::ConsoleEmulator>(config_.devices, eo);
  for (std::size_t a = 0; a < kHands; ++a) {
    emu_->set_plants(plants_->emu_hand[a], &plants_->arm[a], &plants_->wrist[a][0],
                     &plants_->wrist[a][1]);
  }
  if (!options_.truth_path.empty()) {
    truth_ = std::fopen(options_.truth_path.c_str(), "w");
    if (truth_ == nullptr) {
      throw std::runtime_error("emulate --rig: cannot write the truth file " + options_.truth_path);
    }
    std::fprintf(truth_, "%s\n", kRigTruthHeader);
  }
}

RigEmulator::~RigEmulator() {
  stop();
  if (truth_ != nullptr) std::fclose(truth_);
}

void RigEmulator::start() { emu_->start(); }

void RigEmulator::stop() {
  if (emu_) emu_->stop();
  if (truth_ != nullptr) std::fflush(truth_);
}

int64_t RigEmulator::steps() const {
  const std::lock_guard lock(mutex_);
  return steps_;
}

bool RigEmulator::moving() const {
  const std::lock_guard lock(mutex_);
  return moving_;
}

// One physics step of the rig (wall_ns < 0: only the snapshot, before the emulators exist).
void RigEmulator::tick(int64_t wall_ns) noexcept {
  const std::lock_guard lock(mutex_);
  Plants& p = *plants_;
  if (wall_ns >= 0) {
    for (std::size_t a = 0; a < kHands; ++a) {
      const int arm = static_cast<int>(a);
      world_->set_mit_command(arm, p.arm[a].command);
      world_->set_drives_enabled(arm, p.arm[a].enabled);
      for (std::size_t k = 0; k < 2; ++k) {
        world_->wrist_motor(arm, static_cast<int>(k))
            .command(p.wrist[a][k].sign * p.wrist[a][k].iq_a);
      }
    }
    if (!moving_ && p.arm[0].enabled && p.arm[1].enabled) {
      moving_ = true;  // the console switched both arms on: the person starts
      timeline_->start(0);
    }
    if (moving_) {
      timeline_->update(steps_ * period_ns_);
      world_->step();
      ++steps_;
    }
  }
  for (std::size_t a = 0; a < kHands; ++a) {
    const int arm = static_cast<int>(a);
    sim::rig_arm_state(*world_, arm, p.arm[a].q, p.arm[a].qd, p.arm[a].tau);
    for (std::size_t k = 0; k < 2; ++k) {
      p.wrist[a][k].last =
          sim::rig_wrist_state(*world_, arm, static_cast<int>(k), p.wrist[a][k].sign);
    }
  }
  if (wall_ns < 0) return;
  for (std::size_t a = 0; a < kHands; ++a) {
    const int arm = static_cast<int>(a);
    const std::size_t h = p.emu_hand[a];
    emu_->grasp(h).set_angle_deg(
        sim::as5600_reading_deg(config_.console.grasp, arm, world_->grasp_lever_deg(arm)));
    const bool level = world_->pedal(arm);
    if (level != pedal_[a]) {
      pedal_[a] = level;
      if (level) {
        emu_->pedal(h).press();
      } else {
        emu_->pedal(h).release();
      }
    }
  }
  if (truth_ != nullptr && moving_) {
    const core::Vec3 r = world_->X_WT(0).translation();
    const core::Vec3 l = world_->X_WT(1).translation();
    std::fprintf(truth_, "%lld,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%d,%d\n",
                 static_cast<long long>(wall_ns), r.x(), r.y(), r.z(), l.x(), l.y(), l.z(),
                 pedal_[0] ? 1 : 0, pedal_[1] ? 1 : 0);
  }
}

}  // namespace openmaster::session
