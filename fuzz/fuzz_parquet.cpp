// libFuzzer target: see harness_parquet.hpp and run.sh.
#include "harness_parquet.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return openmaster::fuzz::run_parquet(data, size);
}
