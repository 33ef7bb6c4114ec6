// Replays every hand-made bad input of fuzz/corpus/mcap/ through its fuzz harness
// (fuzz/harness_mcap.hpp) under the normal test build: an invariant violation aborts the test.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "../../fuzz/harness_mcap.hpp"

namespace openmaster::fuzz {
namespace {

TEST(FuzzCorpus, McapEveryFileRunsClean) {
  const std::filesystem::path dir =
      std::filesystem::path(OPENMASTER_SOURCE_DIR) / "fuzz" / "corpus" / "mcap";
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir;
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                     std::istreambuf_iterator<char>());
    SCOPED_TRACE(entry.path().filename().string());
    EXPECT_EQ(run_mcap(bytes.data(), bytes.size()), 0);
    ++files;
  }
  EXPECT_GE(files, 10);
}

}  // namespace
}  // namespace openmaster::fuzz
