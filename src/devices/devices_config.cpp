#include "devices/devices_config.hpp"

#include <cstdio>
#include <stdexcept>
#include <string>

namespace openmaster::devices {

namespace {

[[noreturn]] void refuse(const std::string& key, const std::string& why) {
  throw std::invalid_argument("devices config: " + key + ": " + why);
}

std::string hex(int v) {
  char b[16];
  std::snprintf(b, sizeof(b), "0x%X", v);
  return b;
}

std::string hand_key(std::size_t h) { return "hands[" + std::to_string(h) + "]"; }

}  // namespace

void validate_devices_config(const DevicesConfig& config) {
  const auto& hands = config.hands;
  // Interfaces and paths name real buses and nodes only with the hardware backend (the emulated
  // one gives every bus and device its own).
  const bool hardware = config.backend == DeviceBackend::kHardware;
  if (hands.empty() || hands.size() > 2) {
    refuse("hands", "a console has one or two hands, got " + std::to_string(hands.size()));
  }
  for (std::size_t h = 0; h < hands.size(); ++h) {
    const HandDevicesConfig& hand = hands[h];
    const std::string k = hand_key(h);
    if (hand.side != "right" && hand.side != "left") {
      refuse(k + ".side", "must be right or left, got '" + hand.side + "'");
    }
    for (std::size_t a = 0; a < 2; ++a) {
      const Mf4005Config& w = hand.wrist[a];
      const std::string wk = k + ".wrist[" + std::to_string(a) + "]";
      if (w.motor_id < 1 || w.motor_id > 32) {
        refuse(wk + ".motor_id", "must be 1…32, got " + std::to_string(w.motor_id));
      }
      if (w.reply_id_base != 0x140 && w.reply_id_base != 0x180) {
        refuse(wk + ".reply_id_base",
               "must be 320 (0x140) or 384 (0x180), got " + std::to_string(w.reply_id_base));
      }
      if (hardware && hand.wrist_can.interface == hand.arm_can.interface && w.motor_id >= 16 &&
          w.motor_id <= 31) {
        refuse(wk + ".motor_id", "ID " + std::to_string(w.motor_id) + " (command frame " +
                                     hex(0x140 + w.motor_id) +
                                     ") would clash with the PiPER's motion frames 0x150…0x15F "
                                     "on the shared bus " +
                                     hand.arm_can.interface);
      }
    }
    if (hand.wrist[0].motor_id == hand.wrist[1].motor_id) {
      refuse(k + ".wrist", "both axes have motor_id " + std::to_string(hand.wrist[0].motor_id));
    }
    for (std::size_t o = 0; o < h; ++o) {
      const HandDevicesConfig& other = hands[o];
      const std::string ok = hand_key(o);
      if (other.side == hand.side) refuse(k + ".side", "'" + hand.side + "' is also " + ok);
      if (hardware && other.arm_can.interface == hand.arm_can.interface) {
        refuse(k + ".arm_can.interface", "'" + hand.arm_can.interface + "' is also " + ok +
                                             "'s: one PiPER per bus (both answer the same IDs)");
      }
      if (hardware && other.wrist_can.interface == hand.wrist_can.interface) {
        for (const Mf4005Config& a : hand.wrist) {
          for (const Mf4005Config& b : other.wrist) {
            if (a.motor_id == b.motor_id) {
              refuse(k + ".wrist", "motor_id " + std::to_string(a.motor_id) + " is also on " + ok +
                                       "'s wrist bus '" + hand.wrist_can.interface + "'");
            }
          }
        }
      }
      if (hardware && other.grasp.path == hand.grasp.path) {
        refuse(k + ".grasp.path", "'" + hand.grasp.path + "' is also " + ok + "'s grasp sensor");
      }
      if (hardware && other.pedal.path == hand.pedal.path) {
        if (other.pedal.key_code == hand.pedal.key_code) {
          refuse(k + ".pedal", "the same node as " + ok + ".pedal (" + hand.pedal.path +
                                   ") with the same key_code " +
                                   std::to_string(hand.pedal.key_code) +
                                   ": one pedal would clutch both hands");
        }
        if (other.pedal.grab || hand.pedal.grab) {
          refuse(k + ".pedal.grab", "both hands read " + hand.pedal.path +
                                        ": grab must be false on both (a grab hides the events "
                                        "from the other hand's reader)");
        }
      }
    }
  }
}

}  // namespace openmaster::devices
