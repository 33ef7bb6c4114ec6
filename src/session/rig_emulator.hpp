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
#include <optional>
#include <string>

#include "devices/emulator_console.hpp"
#include "session/console_session.hpp"
#include "session/operator_timeline.hpp"
#include "sim/calibration_rig.hpp"
#include "sim/leader_world.hpp"
#include "sim/operator_model.hpp"

namespace openmaster::session {

struct RigEmulatorOptions {
  std::string dir;  // device links (created)
  Scenario scenario = Scenario::kProcedure;
  uint64_t seed = 0;         // 0: the config's seeds as they are
  double duration_s = 30.0;  // the operator plan's length, s
  std::string truth_path;    // "" = no truth file
  // The person on request (calibration on hardware, docs/hardware.md): a file of JSON lines,
  // read as they are appended, each one action of the simulated person at one hand —
  //   {"op":"hold","side":"right"}        grip the handle still (firm grip; pedal, lever kept)
  //   {"op":"release","side":"right"}     hands off the handle (any load taken off too)
  //   {"op":"load","side":"right","axis":8,"load_g":4,"lever_mm":50}   hang a known load
  //   {"op":"unload","side":"right"}      take it off
  //   {"op":"grasp","side":"right","closed":true}   levers fully closed (false: open)
  //   {"op":"pedal","side":"right","pressed":true}  press (false: release) the hand's pedal
  //   {"op":"guide","side":"right","q":[j1,…,j6]}   take the arm by its links, bring it to
  //                                       that posture (rad) and hold it there (until release;
  //                                       without "q": hold it where it is)
  // ("side":"both" acts on both hands). When set, the scripted operator is off: the person
  // starts hands off, levers open, pedals up, and the rig steps as soon as either arm is
  // enabled (a calibration drives one hand; an arm not switched on lies on its rest, held at its
  // start posture). Each applied line prints "emulate: operator: …".
  std::string operator_commands;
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
  // The longest wall-clock gap between two emulator cycles so far (1 ms when on time), ns: a
  // device that went silent for longer than a driver's watchdog shows here.
  [[nodiscard]] int64_t worst_cycle_gap_ns() const;
  // The rig's true wrist parameters per side, as YAML (what the wrist calibration steps should
  // recover): drive-reported/commanded ratio, K_t, stiction and its friction current, and the
  // Eq. 2 gravity current (commanded A, motor sign) on a 0.1 rad grid of wrist postures with the
  // arm at its start posture.
  [[nodiscard]] std::string wrist_truth_yaml() const;
  // The Eq. 1 parameters `calibrate arm-gravity` should recover on this rig per side, as YAML:
  // least squares of true gravity / drive scale on the model gravity over the postures (and
  // sweeps) the step visits from the arm's start posture with `postures` postures.
  [[nodiscard]] std::string arm_truth_yaml(int postures) const;

 private:
  struct Plants;
  // What the simulated person does at one hand when operator_commands is set.
  struct Person {
    bool grip = false;
    int load_axis = 1;  // 0 = q7, 1 = q8
    double load_nm = 0.0;
    double lever_deg = 0.0;
    bool pedal = false;
    std::optional<sim::ArmGuide> guide;  // the arm in the person's hands
  };
  void tick(int64_t wall_ns) noexcept;
  void poll_operator_commands() noexcept;
  void apply_operator_command(const std::string& line);
  void act_person(int64_t sim_ns) noexcept;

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
  std::array<Person, 2> person_{};
  std::unique_ptr<sim::OperatorModel> grip_;
  std::array<devices::MitCommand, 2> rest_{};  // an arm not switched on rests here (operator mode)
                                               // // the gripping hands' impedance (operator mode)
  int commands_fd_ = -1;
  std::string commands_carry_;
  int64_t commands_polls_ = 0;
  int64_t commands_line_ = 0;
  int64_t last_wall_ns_ = -1, worst_gap_ns_ = 0;
};

}  // namespace openmaster::session
