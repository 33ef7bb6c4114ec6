// Replays every hand-made bad input of fuzz/corpus/master_state/ through its fuzz harness
// (fuzz/harness_master_state.hpp) under the normal test build: an invariant violation aborts the
// test.
#include <gtest/gtest.h>

#include "../../fuzz/corpus_replay.hpp"
#include "../../fuzz/harness_master_state.hpp"

namespace openmaster::fuzz {
namespace {

TEST(FuzzCorpus, MasterStateEveryFileRunsClean) {
  EXPECT_GE(replay_corpus("master_state", &run_master_state), 10U);
}

}  // namespace
}  // namespace openmaster::fuzz
