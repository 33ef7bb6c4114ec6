#pragma once
// The console's device set as one config (config/devices_*.yaml): per hand a PiPER on its CAN
// interface, two MF4005 wrist axes on a second interface, a grasp sensor and the hand's clutch
// pedal (the paper's console has two foot pedals, one per hand: each its own evdev node and key
// code, or one node with a key code per hand — evdev gives every reader each event, so the two
// hands then read the same node, and neither may grab it).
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
  EvdevPedalConfig pedal;  // this hand's clutch pedal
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
    v("pedal", pedal);
  }
};

struct DevicesConfig {
  DeviceBackend backend = DeviceBackend::kHardware;  // the drivers' backends: hardware, emulated
  std::vector<HandDevicesConfig> hands{HandDevicesConfig{}};
  template <class V>
  void visit(V& v) {
    v.choice("backend", backend,
             {{"hardware", DeviceBackend::kHardware}, {"emulated", DeviceBackend::kEmulated}});
    v("hands", hands);
  }
};

// Checks the whole device set before anything is opened; throws std::invalid_argument naming the
// key path (hands[i]…), the values and why:
//  - one or two hands, sides right/left, each side once;
//  - per hand: MF4005 IDs 1…32 and distinct, reply_id_base 0x140 or 0x180; (hardware) the
//    PiPER's bus not shared with an MF4005 whose ID is 16…31 (its IDs 0x150…0x15F are the
//    PiPER's motion frames) unless the wrist is on a bus of its own;
//  - across hands (hardware backend: the emulated one gives every bus and node its own): no two
//    PiPERs on one interface; wrist axes that share an interface have
//    distinct IDs; grasp sensors on distinct paths;
//  - pedals: hands that read the same node need distinct key codes and grab: false (a grab would
//    hide the events from the other hand); distinct nodes may use any key codes.
void validate_devices_config(const DevicesConfig& config);

}  // namespace openmaster::devices
