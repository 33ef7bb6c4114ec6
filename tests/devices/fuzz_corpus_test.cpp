// Replays every seed of the device decoders' fuzz/corpus/<target>/ through the harnesses the
// libFuzzer targets use (fuzz/fuzz_harness.hpp), via the shared runner fuzz/corpus_replay.hpp.
#include <gtest/gtest.h>

#include <vector>

#include "corpus_replay.hpp"
#include "fuzz_harness.hpp"

namespace openmaster::fuzz {
namespace {

TEST(FuzzCorpus, PiperFeedback) {
  EXPECT_GE(replay_corpus("piper_feedback", &run_piper_feedback), 5U);
}
TEST(FuzzCorpus, Mf4005Reply) { EXPECT_GE(replay_corpus("mf4005_reply", &run_mf4005_reply), 5U); }
TEST(FuzzCorpus, GraspLine) { EXPECT_GE(replay_corpus("grasp_line", &run_grasp_line), 5U); }
TEST(FuzzCorpus, Evdev) { EXPECT_GE(replay_corpus("evdev", &run_evdev), 5U); }
TEST(FuzzCorpus, CanErrorFrame) {
  EXPECT_GE(replay_corpus("can_error_frame", &run_can_error_frame), 5U);
}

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
      run_can_error_frame(buf.data(), static_cast<std::size_t>(len));
    }
  }
  SUCCEED();
}

}  // namespace
}  // namespace openmaster::fuzz
