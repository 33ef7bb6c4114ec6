// libFuzzer target: see harness_master_state.hpp and run.sh.
#include "harness_master_state.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return openmaster::fuzz::run_master_state(data, size);
}
