#pragma once
// The console's device set as one config (config/devices_*.yaml): per hand a PiPER on its CAN
// interface, two MF4005 wrist axes on a second interface, a grasp sensor; one clutch pedal.
// `backend: emulated` runs the same drivers against the protocol emulators (virtual CAN, pty,
// pipe) instead of the hardware; the interface names and device paths are then unused.

#include <array>
#include <string>
#include <vector>

#include "devices/can_socket.hpp"
#include "devices/device.hpp"
#include "devices/grasp_serial.hpp"
#include "devices/mf4005_motor.hpp"
#include "devices/pedal_evdev.hpp"
#include "devices/piper_arm.hpp"

namespace openmaster::devices {

struct HandDevicesConfig {
  std::string side = "right";  // right | left
  SocketCanConfig arm_can;     // the PiPER's bus (one arm per bus)
  PiperConfig arm;
  SocketCanConfig wrist_can;  // both wrist axes share this bus
  std::array<Mf4005Config, 2> wrist{};
  GraspSerialConfig grasp;
  HandDevicesConfig() {
    arm_can.interface = "can0";
    wrist_can.interface = "can1";
    wrist[0].name = "wrist_q7";
    wrist[0].motor_id = 2;
    wrist[1].name = "wrist_q8";
    wrist[1].motor_id = 4;
  }
  template <class V>
  void visit(V& v) {
    v("side", side);
    v("arm_can", arm_can);
    v("arm", arm);
    v("wrist_can", wrist_can);
    v("wrist", wrist);
    v("grasp", grasp);
  }
};

struct DevicesConfig {
  DeviceBackend backend = DeviceBackend::kHardware;  // the drivers' backends: hardware, emulated
  std::vector<HandDevicesConfig> hands{HandDevicesConfig{}};
  EvdevPedalConfig pedal;
  template <class V>
  void visit(V& v) {
    v.choice("backend", backend,
             {{"hardware", DeviceBackend::kHardware}, {"emulated", DeviceBackend::kEmulated}});
    v("hands", hands);
    v("pedal", pedal);
  }
};

}  // namespace openmaster::devices
