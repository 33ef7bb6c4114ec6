// libFuzzer target: see harness_config.hpp and run.sh.
#include "harness_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return openmaster::fuzz::run_config(data, size);
}
