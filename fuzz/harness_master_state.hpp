#pragma once
// Fuzz harness: MasterState wire codec (link/codec.hpp). Takes arbitrary bytes, drives one decoder
// and checks its invariants (a violation aborts). Used by the libFuzzer target of the same name
// (fuzz/run.sh) and by the corpus replay test in the normal build, which runs every file of
// fuzz/corpus/<target>/.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include "link/codec.hpp"

namespace openmaster::fuzz {

#ifndef OPENMASTER_FUZZ_CHECK_DATA
#define OPENMASTER_FUZZ_CHECK_DATA
inline void check_data(bool ok) {
  if (!ok) std::abort();
}
#endif

// MasterState: decode either fills the output with a state that validates and re-encodes to
// exactly the input bytes, or leaves it untouched and names a reason.
inline int run_master_state(const uint8_t* data, std::size_t n) {
  link::MasterState out;
  out.seq = 0xA5A5A5A5U;
  out.grasp = 0.25;
  const link::MasterState sentinel = out;
  const link::DecodeStatus st = link::decode({data, n}, out);
  if (!st.ok()) {
    check_data(out == sentinel);
    check_data(st.field != nullptr);
    check_data(std::string(link::decode_error_name(st.error)) != "unknown error");
    if (n != link::kMasterStateWireSize) check_data(st.error == link::DecodeError::kWrongSize);
    return 0;
  }
  check_data(n == link::kMasterStateWireSize);
  check_data(link::validate(out).ok());
  std::array<uint8_t, link::kMasterStateWireSize> again{};
  link::encode(out, again);
  check_data(std::memcmp(again.data(), data, n) == 0);
  check_data(out.grasp >= 0.0 && out.grasp <= 1.0);
  for (double p : out.position_W_m) check_data(std::isfinite(p));
  return 0;
}

}  // namespace openmaster::fuzz
