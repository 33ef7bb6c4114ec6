#pragma once
// RigEmulator: a whole console's devices, emulated for a console in another process, with the
// MuJoCo leader rig and the simulated operator behind them — `openmaster emulate --rig`. The
// devices are devices::ConsoleEmulator's (PiPER and MF4005 behind emulated SLCAN adapters on
// ptys, the grasp's CSV on a pty, the pedals' input events on FIFOs); their plant is the rig of
// `console --devices emulated` (the same plant mappings, sim::rig_mit_command & co.), stepped at
// its physics rate on the wall clock, and the operator timeline of that mode moves the handles
// (the same scenario and seed give the same script). So `console --devices hardware` runs against
// a process that talks like the hardware and moves like a person at the handles.
//
//   RigEmulator rig(config, {.dir = "/tmp/om", .scenario = kBench, .seed = 5, ...}, source_dir);
//   rig.start();                     // ptys up; the rig rests until both arms are enabled
//   write(rig.console_config());     // the device file for the console
//   write(rig.leader_configs());     // the rig's own parameters, as a calibration would find
//
// The rig rests (no physics step) until both PiPERs' drives are enabled — a real arm lies on its
// rest until the console switches it on — then the operator timeline starts. Every physics step
// appends one line to the truth file (when given): the wall clock the step's state went out at
// and each hand's true tool point, so the console's estimate can be scored against it.
//
// Threads: the plant is stepped on the emulator thread; the SLCAN adapters' threads hand drive
// commands to it and read the last stepped state through one mutex (never the world itself).

#include <array>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <mutex>
#include <string>

#include "devices/emulator_console.hpp"
#include "session/console_session.hpp"
#include "session/operator_timeline.hpp"
#include "sim/leader_world.hpp"

namespace openmaster::session {

struct RigEmulatorOptions {
  std::string dir;  // device links (created)
  Scenario scenario = Scenario::kProcedure;
  uint64_t seed = 0;         // 0: the config's seeds as they are
  double duration_s = 30.0;  // the operator plan's length, s
  std::string truth_path;    // "" = no truth file
};

// The truth file's header line.
inline constexpr const char* kRigTruthHeader =
    "wall_ns,right_x_m,right_y_m,right_z_m,left_x_m,left_y_m,left_z_m,right_pedal,left_pedal";

class RigEmulator {
 public:
  // `config.devices` is the console's hardware device file (motor IDs, reply IDs, key codes);
  // the rig, the operator and the grasp model come from the rest of `config` as in
  // `console --devices emulated`. Throws naming what could not be built.
  RigEmulator(const ConsoleSessionConfig& config, RigEmulatorOptions options,
              const std::string& source_dir);
  ~RigEmulator();
  RigEmulator(const RigEmulator&) = delete;
  RigEmulator& operator=(const RigEmulator&) = delete;

  void start();
  void stop();

  [[nodiscard]] devices::DevicesConfig console_config() const { return emu_->console_config(); }
  [[nodiscard]] std::vector<std::string> device_lines() const { return emu_->device_lines(); }
  // The right and the left hand's leader configs for this rig (its true parameters).
  [[nodiscard]] const std::array<leader::LeaderConfig, 2>& leader_configs() const {
    return leader_;
  }
  [[nodiscard]] devices::ConsoleEmulator& devices() { return *emu_; }
  // Physics steps so far, and whether the operator has started (both arms enabled).
  [[nodiscard]] int64_t steps() const;
  [[nodiscard]] bool moving() const;

 private:
  struct Plants;
  void tick(int64_t wall_ns) noexcept;

  ConsoleSessionConfig config_;
  RigEmulatorOptions options_;
  std::unique_ptr<sim::LeaderWorld> world_;
  std::unique_ptr<OperatorTimeline> timeline_;
  std::array<leader::LeaderConfig, 2> leader_;
  mutable std::mutex mutex_;  // the mailboxes and the snapshot in plants_
  std::unique_ptr<Plants> plants_;
  std::unique_ptr<devices::ConsoleEmulator> emu_;
  std::FILE* truth_ = nullptr;
  int64_t steps_ = 0;
  int64_t period_ns_ = 1'000'000;
  bool moving_ = false;
  std::array<bool, 2> pedal_{};
};

}  // namespace openmaster::session
