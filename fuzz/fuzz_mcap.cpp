// libFuzzer target: see harness_mcap.hpp and run.sh.
#include "harness_mcap.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return openmaster::fuzz::run_mcap(data, size);
}
