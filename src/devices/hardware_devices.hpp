#pragma once
// The console's real devices, built from its device file: per hand a PiPER (SocketCAN or SLCAN),
// two MF4005 axes on the wrist bus, the grasp sensor's serial port and the hand's pedal node.
// preflight() is the safe start's first half — before any torque frame is sent, every device
// answers (configure), each PiPER's firmware is read and its MIT band checked against the one
// the configuration expects, and every joint is inside its limits; each refusal names the device
// and what was read.
//
//   HardwareDevices hw(config, clock);   // validates the whole file, opens every bus (may throw)
//   hw.preflight(expect);                // configure + checks (may throw); nothing moves yet
//   … leader::ConsoleHand over hw.hand(0) / hw.hand(1) …

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "devices/can_open.hpp"
#include "devices/devices_config.hpp"
#include "devices/grasp_serial.hpp"
#include "devices/mf4005_motor.hpp"
#include "devices/pedal_evdev.hpp"
#include "devices/piper_arm.hpp"

namespace openmaster::devices {

struct HandHardware {
  std::string side;
  std::unique_ptr<CanBus> arm_bus;
  std::array<std::unique_ptr<CanBus>, 2> wrist_bus;
  std::unique_ptr<PiperArm> arm;
  std::array<std::unique_ptr<Mf4005Motor>, 2> wrist;
  std::unique_ptr<GraspSerial> grasp;
  std::unique_ptr<EvdevPedal> pedal;
};

struct PreflightOptions {
  // The PiPER firmware the console was set up for ("S-V1.8-8"): the arm's must be in the same MIT
  // band (hardware-protocols §1.4), else the start is refused. "" accepts any known band.
  std::string expect_firmware = "S-V1.8-8";
  // Accept a firmware whose version does not parse, or a band other than the expected one (the
  // user says so explicitly; printed).
  bool allow_firmware_mismatch = false;
  // How far inside the §1.7 limits each joint must be at start, rad.
  double joint_limit_margin_rad = 0.0;
  double feedback_wait_s = 0.5;  // how long to wait for the first joint feedback, s
  template <class V>
  void visit(V& v) {
    v("expect_firmware", expect_firmware);
    v("allow_firmware_mismatch", allow_firmware_mismatch);
    v("joint_limit_margin_rad", joint_limit_margin_rad);
    v("feedback_wait_s", feedback_wait_s);
  }
};

// PiPER joint limits (hardware-protocols §1.7, SDK/firmware defaults), rad.
inline constexpr std::array<double, kArmJoints> kPiperJointMin{-2.6179, 0.0,   -2.967,
                                                               -1.745,  -1.22, -2.0944};
inline constexpr std::array<double, kArmJoints> kPiperJointMax{2.6179, 3.14, 0.0,
                                                               1.745,  1.22, 2.0944};

class HardwareDevices {
 public:
  // Throws std::invalid_argument (the file: validate_devices_config) or std::runtime_error (a bus
  // that cannot be opened, naming the interface).
  HardwareDevices(const DevicesConfig& config, const core::Clock& clock);
  ~HardwareDevices();
  HardwareDevices(const HardwareDevices&) = delete;
  HardwareDevices& operator=(const HardwareDevices&) = delete;

  // configure() every device and check firmware bands and joint limits. Throws std::runtime_error
  // "<device>: <what was read>" on the first refusal; nothing has been commanded then. Returns
  // one line per hand of what was found (firmware, joints), for the log.
  std::vector<std::string> preflight(const PreflightOptions& options);

  [[nodiscard]] std::size_t hands() const { return hands_.size(); }
  [[nodiscard]] HandHardware& hand(std::size_t h) { return hands_.at(h); }
  [[nodiscard]] const DevicesConfig& config() const { return config_; }

 private:
  DevicesConfig config_;
  CanBusOpener opener_;  // owns the SLCAN ports: declared before the buses, destroyed after
  std::vector<HandHardware> hands_;
};

}  // namespace openmaster::devices
