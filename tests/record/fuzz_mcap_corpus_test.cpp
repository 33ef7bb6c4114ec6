// Replays every hand-made bad input of fuzz/corpus/mcap/ through its fuzz harness
// (fuzz/harness_mcap.hpp) under the normal test build: an invariant violation aborts the test.
#include <gtest/gtest.h>

#include "../../fuzz/corpus_replay.hpp"
#include "../../fuzz/harness_mcap.hpp"

namespace openmaster::fuzz {
namespace {

TEST(FuzzCorpus, McapEveryFileRunsClean) { EXPECT_GE(replay_corpus("mcap", &run_mcap), 10U); }

}  // namespace
}  // namespace openmaster::fuzz
