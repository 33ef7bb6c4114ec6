#pragma once
// The emulated console: the real device drivers (PiperArm, Mf4005Motor, GraspSerial, EvdevPedal)
// talking the real bytes to the protocol emulators (PiperEmulator and Mf4005Emulator on virtual
// CAN buses, GraspEmulator on a pty, PedalEmulator on a pipe), whose plant is the MuJoCo leader
// rig (LeaderWorld) — the same world, operator model and scheduler as the simulated console
// (SimConsole), so that a controller run on these devices can be compared with one run on the
// simulated devices directly.
//
// Plant adapters (documented choices):
//  - PiPER: the decoded MIT commands go to LeaderWorld::set_mit_command (the world's drive model
//    applies them at every physics step); a joint whose drive is disabled gets a zero command;
//    e-stop = zero torque plus kd = 2 N·m·s/rad (brake to a slow stop). Feedback reports the
//    world's joints 1–6 and the drive's own torque estimate (DriveOutput::tau_cmd_nm).
//  - MF4005: iq → WristMotorModel::command; replies report sign·q (rad), sign·q̇, the delivered
//    current and the case temperature, sign = truth.wrist_motor_sign × the driver's `sign`.
//  - Grasp: the emulated XIAO writes the AS5600 reading of the rig's lever angle (SimGraspConfig:
//    12-bit counts, zero, sign, gear — as SimGraspSensor) with 2 decimals at its rate.
//  - Pedal: one emulated pedal (and one EvdevPedal) per hand, fed by that hand's pedal level in
//    the rig (the operator model drives a pedal per hand); names "<pedal.name>_<side>".
//
// Lockstep (simulated time, faster than real time): everything runs in the scheduler's thread
// except GraspSerial's reader thread. CAN emulators answer synchronously inside send() and emit
// their periodic feedback from a node at every physics tick. A grasp sample is written to the
// pty and the node then waits (bounded, wall clock) until the driver has parsed it, so its stamp
// is the simulated time of the sample; a sample not parsed within the timeout is counted.
//
// Node order inside a tick (register the operator first, then attach(), then the controllers):
// pedal edges → grasp samples (167 Hz) → CAN feedback due → [controllers] → physics.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "core/clock.hpp"
#include "devices/can_virtual.hpp"
#include "devices/devices_config.hpp"
#include "devices/emulator_grasp.hpp"
#include "devices/emulator_mf4005.hpp"
#include "devices/emulator_pedal.hpp"
#include "devices/emulator_piper.hpp"
#include "devices/grasp_serial.hpp"
#include "devices/mf4005_motor.hpp"
#include "devices/pedal_evdev.hpp"
#include "devices/piper_arm.hpp"
#include "sim/leader_world.hpp"
#include "sim/scheduler.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::sim {

struct EmulatedConsoleConfig {
  SimConsoleConfig console;        // world, scheduler, grasp sensor model (`devices` unused)
  devices::DevicesConfig devices;  // driver settings; hands with side right and left
  std::string piper_firmware = "S-V1.8-8";  // what the emulated PiPERs report on 0x4AF
  int grasp_handshake_timeout_ms = 2000;    // wall ms to wait for the driver to parse a sample
  template <class V>
  void visit(V& v) {
    v("console", console);
    v("devices", devices);
    v("piper_firmware", piper_firmware);
    v("grasp_handshake_timeout_ms", grasp_handshake_timeout_ms);
  }
};

// Frames and samples across the emulator/driver boundary, cumulative since activation.
struct EmulatedLinkStats {
  int64_t cycles = 0;               // account_cycle() calls
  int64_t arm_short_cycles = 0;     // a PiPER driver decoded < 10 new feedback frames in a cycle
  int64_t wrist_short_cycles = 0;   // a wrist driver decoded no new reply in a cycle
  uint64_t arm_frames_sent = 0;     // by the PiPER emulators
  uint64_t arm_frames_decoded = 0;  // by the PiPER drivers (+ still queued at the host)
  uint64_t arm_frames_bad = 0;      // malformed at the drivers
  uint64_t wrist_replies_sent = 0;
  uint64_t wrist_replies_decoded = 0;  // (+ still queued at the host)
  uint64_t wrist_replies_bad = 0;      // malformed at the drivers
  uint64_t can_overruns = 0;           // host receive queues that overflowed
  uint64_t grasp_lines = 0;            // sample lines written by the XIAO emulators
  uint64_t grasp_samples = 0;          // samples parsed by the drivers
  uint64_t grasp_timeouts = 0;         // samples not parsed within the handshake timeout
  uint64_t grasp_garbage = 0;
  uint64_t pedal_edges = 0;  // edges written by the pedal emulators
  // Frames or samples sent and never decoded, plus short cycles.
  [[nodiscard]] uint64_t missed() const {
    const auto gap = [](uint64_t a, uint64_t b) { return a > b ? a - b : 0; };
    return gap(arm_frames_sent, arm_frames_decoded) +
           gap(wrist_replies_sent, wrist_replies_decoded) + arm_frames_bad + wrist_replies_bad +
           can_overruns + gap(grasp_lines, grasp_samples) + grasp_timeouts +
           static_cast<uint64_t>(arm_short_cycles + wrist_short_cycles);
  }
};

// The plant mappings of the emulated PiPER and MF4005 onto the rig (documented above), shared
// with the rig behind `openmaster emulate` (session::RigEmulator).
// The world's MIT command for a PiPER's decoded drive state; `any` = some drive is enabled.
devices::MitCommand rig_mit_command(
    const std::array<devices::piper::MitJointCommand, devices::kArmJoints>& command,
    const std::array<bool, devices::kArmJoints>& enabled, bool estop, bool& any) noexcept;
// A PiPER's feedback from the world: joints 1–6 and the drive's torque estimate.
void rig_arm_state(const LeaderWorld& world, int arm, devices::ArmVector& q_rad,
                   devices::ArmVector& qd_rad_s, devices::ArmVector& tau_nm) noexcept;
// An MF4005's reply state from the world (`sign`: the driver's direction on the rig's motor).
devices::Mf4005PlantState rig_wrist_state(const LeaderWorld& world, int arm, int axis,
                                          double sign) noexcept;

class EmulatedConsole {
 public:
  // Builds the world, the emulators (pty links in a fresh /tmp directory) and the drivers.
  // Throws core::ConfigError / std::runtime_error with context.
  EmulatedConsole(const EmulatedConsoleConfig& config, core::SimClock& clock,
                  const std::string& source_dir = ".");
  ~EmulatedConsole();
  EmulatedConsole(const EmulatedConsole&) = delete;
  EmulatedConsole& operator=(const EmulatedConsole&) = delete;

  // Registers the physics and the emulator nodes with the scheduler (physics rate = world's).
  void attach(LockstepScheduler& scheduler);
  // Interface pointers of the drivers (configure/activate them through leader::ConsoleHand).
  [[nodiscard]] ConsoleDevices devices();
  // Call once per 200 Hz control cycle, after the controllers ran: updates link_stats().
  void account_cycle() noexcept;
  [[nodiscard]] const EmulatedLinkStats& link_stats() const { return stats_; }

  LeaderWorld& world() { return *world_; }
  [[nodiscard]] const EmulatedConsoleConfig& config() const { return config_; }
  devices::PiperArm& arm(int a);
  devices::PiperEmulator& arm_emulator(int a);
  devices::Mf4005Motor& wrist(int a, int k);
  devices::Mf4005Emulator& wrist_emulator(int a, int k);
  devices::GraspSerial& grasp(int a);
  devices::GraspEmulator& grasp_emulator(int a);
  devices::EvdevPedal& pedal(int a);

 private:
  struct Hand;
  static std::size_t idx(int i) { return static_cast<std::size_t>(i); }
  Hand& hand(int a);
  void pedal_tick() noexcept;
  void grasp_tick(int64_t now_ns) noexcept;
  void can_tick(int64_t now_ns) noexcept;

  EmulatedConsoleConfig config_;
  core::SimClock& clock_;
  std::unique_ptr<LeaderWorld> world_;
  std::string dir_;
  std::array<std::unique_ptr<Hand>, kRigArms> hands_;
  EmulatedLinkStats stats_;
  int64_t grasp_t0_ns_ = 0;
};

}  // namespace openmaster::sim
