#pragma once
// Fuzz harness: YAML config loader (core/config.hpp) with leader::LeaderConfig. Takes arbitrary
// bytes, drives one decoder and checks its invariants (a violation aborts). Used by the libFuzzer
// target of the same name (fuzz/run.sh) and by the corpus replay test in the normal build,
// which runs every file of fuzz/corpus/<target>/.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "core/config.hpp"
#include "leader/config.hpp"

namespace openmaster::fuzz {

#ifndef OPENMASTER_FUZZ_CHECK_DATA
#define OPENMASTER_FUZZ_CHECK_DATA
inline void check_data(bool ok) {
  if (!ok) std::abort();
}
#endif

// Config loader: any text either loads (then validate() decides, and a loaded config writes back
// to YAML that loads to the same config) or fails with core::ConfigError — never another
// exception, never a crash.
inline int run_config(const uint8_t* data, std::size_t n) {
  const std::string text(reinterpret_cast<const char*>(data), n);
  leader::LeaderConfig c = leader::default_leader_config(leader::Side::kRight);
  try {
    core::apply_yaml(c, text, "fuzz.yaml");
  } catch (const core::ConfigError&) {
    return 0;
  }
  try {
    leader::validate(c, "fuzz.yaml");
  } catch (const core::ConfigError&) {
    return 0;
  }
  const std::string y1 = core::to_yaml(c);
  leader::LeaderConfig back = leader::default_leader_config(leader::Side::kRight);
  core::apply_yaml(back, y1, "fuzz-roundtrip.yaml");  // a validated config must reload
  check_data(core::to_yaml(back) == y1);
  return 0;
}

}  // namespace openmaster::fuzz
