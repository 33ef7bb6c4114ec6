#pragma once
// `openmaster check`: opens every configured device, reports firmware / IDs, measured feedback
// rates, temperatures and errors, and a pass/fail per device — without moving anything (the
// PiPER is configured but not enabled, the MF4005s are only asked for status, no current).
// With backend emulated it first starts the protocol emulators (virtual CAN, pty, pipe);
// devices named in CheckOptions::stop get no emulator (to see how a missing device reports).

#include <string>
#include <vector>

#include "devices/devices_config.hpp"

namespace openmaster::devices {

struct CheckOptions {
  double measure_s = 0.5;         // feedback sampling window, s
  std::vector<std::string> stop;  // emulated backend: device names left without an emulator
};

struct CheckRow {
  std::string device;   // configured name
  std::string kind;     // piper | mf4005 | grasp | pedal
  std::string address;  // bus + ID or path
  bool pass = false;
  std::string details;  // firmware, rates, temperatures, errors — or the failure reason
};

std::vector<CheckRow> check_devices(const DevicesConfig& config, const CheckOptions& options);
std::string format_check_table(const std::vector<CheckRow>& rows);

}  // namespace openmaster::devices
