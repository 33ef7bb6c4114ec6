#pragma once
// A whole console's devices, emulated for a console in another process: per hand a PiPER and two
// MF4005 axes, each bus behind an emulated SLCAN USB-CAN adapter on a pty; the grasp sensor on a
// pty (CSV, as the XIAO's USB serial); the hand's foot pedal as an input-event stream on a FIFO.
// Every device node is a link in one directory, and console_config() is the console's hardware
// device file with every interface and path pointing at them — so
// `openmaster console --devices hardware` and `openmaster check` run unchanged against a process
// that talks like the hardware (`openmaster emulate`).
//
//   ConsoleEmulator emu(devices_config, {.dir = "/tmp/om-emulated"});
//   emu.start();                                  // the 1 kHz plant thread and the grasp streams
//   write_yaml(emu.console_config());             // for the console
//
// Links in dir: arm-<side> and wrist-<side> (SLCAN ptys), grasp-<side> (pty), pedal-<side> (FIFO).

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "devices/can_virtual.hpp"
#include "devices/devices_config.hpp"
#include "devices/emulator_grasp.hpp"
#include "devices/emulator_mf4005.hpp"
#include "devices/emulator_pedal.hpp"
#include "devices/emulator_piper.hpp"
#include "devices/emulator_runner.hpp"
#include "devices/emulator_slcan.hpp"

namespace openmaster::devices {

struct ConsoleEmulatorOptions {
  std::string dir;                 // directory for the device links (created if missing)
  PiperEmulatorConfig piper;       // the emulated arms (firmware they report on 0x4AF,
                                   // plant, start posture)
  double grasp_rate_hz = 167.0;    // the XIAO's stream rate
  double grasp_angle_deg = 120.0;  // the grasp's angle at start (open), deg
  // Called on the 1 kHz emulator thread before the CAN emulators step (a plant behind them, e.g.
  // the MuJoCo rig of `openmaster emulate --rig`). Empty: the emulators' own plants.
  std::function<void(int64_t now_ns)> on_tick;
};

class ConsoleEmulator {
 public:
  // Builds every emulator of the configured hands (drivers' settings: motor IDs, reply IDs,
  // pedal key codes). Throws std::runtime_error naming the device when a pty, link or FIFO
  // cannot be made.
  ConsoleEmulator(const DevicesConfig& config, ConsoleEmulatorOptions options);
  ~ConsoleEmulator();
  ConsoleEmulator(const ConsoleEmulator&) = delete;
  ConsoleEmulator& operator=(const ConsoleEmulator&) = delete;

  // Setup, before start(): the plants behind a hand's PiPER and MF4005 emulators (they must be
  // safe to call from the SLCAN adapters' threads and the emulator thread; see PiperPlant).
  void set_plants(std::size_t hand, PiperPlant* arm, Mf4005Plant* wrist_q7, Mf4005Plant* wrist_q8);

  void start();
  void stop();

  // The console's device file: `config` with backend hardware and each hand's arm_can,
  // wrist_can, grasp path and pedal path replaced by this emulator's links.
  [[nodiscard]] DevicesConfig console_config() const;
  // One line per device: "right arm  slcan:/tmp/om/arm-right@1000000" …
  [[nodiscard]] std::vector<std::string> device_lines() const;

  [[nodiscard]] std::size_t hands() const { return hands_.size(); }
  PiperEmulator& piper(std::size_t hand) { return *hands_.at(hand).piper; }
  Mf4005Emulator& wrist(std::size_t hand, std::size_t axis) {
    return *hands_.at(hand).wrist.at(axis);
  }
  GraspEmulator& grasp(std::size_t hand) { return *hands_.at(hand).grasp; }
  PedalEmulator& pedal(std::size_t hand) { return *hands_.at(hand).pedal; }
  SlcanAdapterEmulator& arm_adapter(std::size_t hand) { return *hands_.at(hand).arm_adapter; }
  SlcanAdapterEmulator& wrist_adapter(std::size_t hand) { return *hands_.at(hand).wrist_adapter; }

 private:
  struct Hand {
    std::string side;
    std::unique_ptr<VirtualCanBus> arm_bus, wrist_bus;
    std::unique_ptr<PiperEmulator> piper;
    std::array<std::unique_ptr<Mf4005Emulator>, 2> wrist;
    std::unique_ptr<SlcanAdapterEmulator> arm_adapter, wrist_adapter;
    std::unique_ptr<GraspEmulator> grasp;
    std::unique_ptr<PedalEmulator> pedal;
  };
  std::string link(const std::string& device, const std::string& side) const;

  DevicesConfig config_;
  ConsoleEmulatorOptions options_;
  core::SteadyClock clock_;
  std::vector<Hand> hands_;
  std::unique_ptr<EmulatorRunner> runner_;
};

}  // namespace openmaster::devices
