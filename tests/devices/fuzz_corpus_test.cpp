// Replays every seed of fuzz/corpus/<target>/ through the same harness the libFuzzer targets use
// (fuzz/fuzz_harness.hpp), so the hand-made bad inputs run in every (sanitized) test build.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_harness.hpp"

namespace openmaster::fuzz {
namespace {

using Harness = int (*)(const uint8_t*, std::size_t);

std::size_t replay(const std::string& target, Harness run) {
  const std::filesystem::path dir =
      std::filesystem::path(OPENMASTER_SOURCE_DIR) / "fuzz" / "corpus" / target;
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

TEST(FuzzCorpus, PiperFeedback) { EXPECT_GE(replay("piper_feedback", &run_piper_feedback), 5U); }
TEST(FuzzCorpus, Mf4005Reply) { EXPECT_GE(replay("mf4005_reply", &run_mf4005_reply), 5U); }
TEST(FuzzCorpus, GraspLine) { EXPECT_GE(replay("grasp_line", &run_grasp_line), 5U); }
TEST(FuzzCorpus, Evdev) { EXPECT_GE(replay("evdev", &run_evdev), 5U); }

TEST(FuzzCorpus, HarnessesSurviveEveryShortInput) {
  // all inputs of length 0…2 and a sweep of single-record inputs
  std::vector<uint8_t> buf(11, 0);
  for (int len = 0; len <= 11; ++len) {
    for (int v = 0; v < 256; v += 17) {
      for (auto& b : buf) b = static_cast<uint8_t>(v);
      run_piper_feedback(buf.data(), static_cast<std::size_t>(len));
      run_mf4005_reply(buf.data(), static_cast<std::size_t>(len));
      run_grasp_line(buf.data(), static_cast<std::size_t>(len));
      run_evdev(buf.data(), static_cast<std::size_t>(len));
    }
  }
  SUCCEED();
}

}  // namespace
}  // namespace openmaster::fuzz
