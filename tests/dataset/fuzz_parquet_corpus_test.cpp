// The parquet fuzz target's seeds (fuzz/corpus/parquet/) replayed through its harness in the
// regular (sanitized) build.
#include <gtest/gtest.h>

#include "../../fuzz/corpus_replay.hpp"
#include "../../fuzz/harness_parquet.hpp"

using openmaster::fuzz::replay_corpus;
using openmaster::fuzz::run_parquet;

TEST(FuzzCorpus, ParquetEveryFileRunsClean) {
  EXPECT_GE(replay_corpus("parquet", &run_parquet), 8U);
}
