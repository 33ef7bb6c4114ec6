// Replays every hand-made bad input of fuzz/corpus/config/ through its fuzz harness
// (fuzz/harness_config.hpp) under the normal test build: an invariant violation aborts the test.
#include <gtest/gtest.h>

#include "../../fuzz/corpus_replay.hpp"
#include "../../fuzz/harness_config.hpp"

namespace openmaster::fuzz {
namespace {

TEST(FuzzCorpus, ConfigEveryFileRunsClean) { EXPECT_GE(replay_corpus("config", &run_config), 10U); }

}  // namespace
}  // namespace openmaster::fuzz
