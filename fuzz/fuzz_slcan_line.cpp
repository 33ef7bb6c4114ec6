// libFuzzer target: see fuzz_harness.hpp and run.sh.
#include "fuzz_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return openmaster::fuzz::run_slcan_line(data, size);
}
