#pragma once
// The corpus runner shared by the regular tests: replays every seed of fuzz/corpus/<target>/
// through the same harness the libFuzzer target uses (fuzz_harness.hpp, harness_<target>.hpp),
// so the hand-made bad inputs run in every (sanitized) test build. An invariant violation aborts
// the test; a harness returning non-zero fails it with the file's name.

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace openmaster::fuzz {

using Harness = int (*)(const uint8_t*, std::size_t);

// Returns how many files were replayed (callers assert a minimum, so an empty or missing corpus
// cannot pass).
inline std::size_t replay_corpus(const std::string& target, Harness run) {
  const std::filesystem::path dir =
      std::filesystem::path(OPENMASTER_SOURCE_DIR) / "fuzz" / "corpus" / target;
  EXPECT_TRUE(std::filesystem::is_directory(dir)) << dir;
  if (!std::filesystem::is_directory(dir)) return 0;
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
    SCOPED_TRACE(entry.path().string());
    EXPECT_EQ(run(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), 0);
    ++files;
  }
  return files;
}

}  // namespace openmaster::fuzz
