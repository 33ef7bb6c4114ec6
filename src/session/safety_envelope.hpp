#pragma once
// OpenMaster's safety envelope: the one table of hard bounds on every safety-relevant
// configuration value (docs/safety.md, "Safety envelope"), and what the commands do with it.
//
// The table lives here because it spans the parts (leader, follower, devices, the hardware
// console) and session is the one part that may include them all; the mechanism (walk the
// effective config with its visit(), full YAML paths, `unsafe_overrides:`) is core/envelope.hpp.
//
// A command that loads a config:
//   std::vector<std::string> named;
//   core::apply_file(cfg, path, &named);                 // accepts `unsafe_overrides:`
//   auto used = session::enforce_safety_envelope(cfg, named, path, "openmaster sim");
//   // throws core::EnvelopeError (exit 2); logs each override used once on stderr
//   summary["unsafe_overrides"] = session::overrides_json(used);
//   metadata["unsafe_overrides"] = session::overrides_metadata(used);

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "core/envelope.hpp"

namespace openmaster::session {

// The table (built once). Bounds per struct: leader::ArmControlConfig, WristConfig, ThermalConfig,
// MotionGateConfig, GraspConfig, ClutchConfig; follower::AdapterConfig, RcmConfig;
// devices::PiperConfig, Mf4005Config, GraspSerialConfig, EvdevPedalConfig;
// session::HardwareConsoleConfig.
const core::Envelope& safety_envelope();

// One stderr line per override used: "<who>: UNSAFE OVERRIDE key = value (outside …: why)".
void log_overrides(const std::vector<core::UnsafeOverride>& used, const std::string& who);

// Checks `config` against the table (core::enforce_envelope; throws core::EnvelopeError) and
// logs every override used (log_overrides).
template <core::Visitable T>
std::vector<core::UnsafeOverride> enforce_safety_envelope(const T& config,
                                                          const std::vector<std::string>& named,
                                                          const std::string& source,
                                                          const std::string& who) {
  std::vector<core::UnsafeOverride> used =
      core::enforce_envelope(config, safety_envelope(), named, source);
  log_overrides(used, who);
  return used;
}

// summary.json: [{key, value, min, max, unit, reason, source}, …] ([] when none).
nlohmann::json overrides_json(const std::vector<core::UnsafeOverride>& used);
// MCAP metadata value: "key=value (bound min … max unit); …", or "none".
std::string overrides_metadata(const std::vector<core::UnsafeOverride>& used);
// A top-level YAML line that re-names the overridden keys ("" when none), so a config written back
// out (--dump-config, calibrate) loads again with the same overrides.
std::string overrides_yaml(const std::vector<std::string>& named);

}  // namespace openmaster::session
