#pragma once
// The safety envelope at a command's door (session/safety_envelope.hpp): the effective config is
// checked once the file and the command line have been applied; a value outside its bound ends
// the command with exit code 2 and the refusal (key, value, bound, why) on stderr; the overrides
// that `unsafe_overrides:` let through are logged there and returned for the command to record.

#include <fmt/core.h>

#include <string>
#include <utility>
#include <vector>

#include "openmaster/command.hpp"
#include "session/safety_envelope.hpp"

namespace openmaster::app {

template <core::Visitable T>
std::vector<core::UnsafeOverride> enforce_envelope_or_exit(const T& config,
                                                           const std::vector<std::string>& named,
                                                           const std::string& source,
                                                           const std::string& who) {
  try {
    return session::enforce_safety_envelope(config, named, source.empty() ? "config" : source, who);
  } catch (const core::EnvelopeError& e) {
    fmt::print(stderr, "{}: refusing to start, configuration outside the safety envelope:\n{}\n",
               who, e.what());
    throw cli::ExitCode{2};
  }
}

// A config assembled from several files (the hardware console: device file, right and left
// leader files): each file's `unsafe_overrides:` names keys of that file; as paths of the whole
// config they carry the file's section ({"right", {"arm.torque_limit_nm"}} →
// "right.arm.torque_limit_nm").
inline std::vector<std::string> prefixed_overrides(
    const std::vector<std::pair<std::string, std::vector<std::string>>>& per_file) {
  std::vector<std::string> out;
  for (const auto& [section, keys] : per_file) {
    for (const std::string& k : keys) out.push_back(section + "." + k);
  }
  return out;
}

}  // namespace openmaster::app
