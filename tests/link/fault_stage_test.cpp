// Link fault stage: each fault does what FaultConfig says, measured on a 200 Hz MasterState
// stream; deterministic for a seed; allocation-free per sample; spec parser and YAML visit().
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <set>
#include <stdexcept>
#include <vector>

#include "core/config.hpp"
#include "link/codec.hpp"
#include "link/fault_stage.hpp"
#include "link/inproc.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::link {
namespace {

constexpr int64_t kPeriodNs = 5'000'000;  // 200 Hz
constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

using Bytes = std::array<uint8_t, kMasterStateWireSize>;

Bytes sample_bytes(uint32_t seq, int64_t stamp_ns) {
  MasterState s;
  s.stamp_ns = stamp_ns;
  s.seq = seq;
  s.flags = master_flags::kAll;
  s.clutch = 1;
  s.position_W_m = {0.1 + 1e-5 * seq, 0.0, 0.2};
  Bytes b{};
  encode(s, b);
  return b;
}

struct Delivery {
  int64_t at_ns;
  int64_t publish_ns;
  std::vector<uint8_t> bytes;
  FaultMark mark;
  bool decoded;
  MasterState state;
};

// Publishes n samples at 200 Hz starting at t = start, polls every 1 ms until everything due
// has come out, and returns what was delivered.
std::vector<Delivery> run(FaultStage& stage, int n, int64_t start_ns = 1'000 * kS) {
  std::vector<Delivery> out;
  out.reserve(static_cast<std::size_t>(n) * 2 + 16);
  const int64_t end = start_ns + n * kPeriodNs + 2 * kS;
  int next = 0;
  for (int64_t t = start_ns; t <= end; t += kMs) {
    while (next < n && start_ns + next * kPeriodNs <= t) {
      const int64_t pub = start_ns + next * kPeriodNs;
      const Bytes b = sample_bytes(static_cast<uint32_t>(next) + 1000, pub);
      stage.push(b, pub);
      ++next;
    }
    stage.pop(t, [&](std::span<const uint8_t> bytes, int64_t publish_ns, const FaultMark& m) {
      Delivery d{t, publish_ns, std::vector<uint8_t>(bytes.begin(), bytes.end()), m, false, {}};
      d.decoded = decode(bytes, d.state).ok();
      out.push_back(std::move(d));
    });
  }
  return out;
}

TEST(FaultSpec, ParsesTheDocumentedExample) {
  const FaultConfig c = parse_fault_spec(
      "loss=0.01,burst=5@30s,delay=2ms,jitter=1ms,dup=0.001,reorder=0.001,corrupt=0.001,"
      "stop=40s+2s,clock_step=60s:+50ms,restart=90s+500ms/100s,reorder_delay=7ms,seed=42");
  EXPECT_DOUBLE_EQ(c.loss, 0.01);
  EXPECT_EQ(c.burst_samples, 5U);
  EXPECT_EQ(c.burst_period_ns, 30 * kS);
  EXPECT_EQ(c.delay_ns, 2 * kMs);
  EXPECT_EQ(c.jitter_ns, 1 * kMs);
  EXPECT_DOUBLE_EQ(c.duplicate, 0.001);
  EXPECT_DOUBLE_EQ(c.reorder, 0.001);
  EXPECT_DOUBLE_EQ(c.corrupt, 0.001);
  EXPECT_EQ(c.stop_at_ns, 40 * kS);
  EXPECT_EQ(c.stop_for_ns, 2 * kS);
  EXPECT_EQ(c.stop_period_ns, 0);
  EXPECT_EQ(c.clock_step_at_ns, 60 * kS);
  EXPECT_EQ(c.clock_step_ns, 50 * kMs);
  EXPECT_EQ(c.restart_at_ns, 90 * kS);
  EXPECT_EQ(c.restart_gap_ns, 500 * kMs);
  EXPECT_EQ(c.restart_period_ns, 100 * kS);
  EXPECT_EQ(c.reorder_delay_ns, 7 * kMs);
  EXPECT_EQ(c.seed, 42U);
  EXPECT_TRUE(c.any());

  // Round trip through the writer.
  const FaultConfig back = parse_fault_spec(to_fault_spec(c));
  EXPECT_EQ(core::to_yaml(back), core::to_yaml(c));

  EXPECT_FALSE(parse_fault_spec("none").any());
  EXPECT_FALSE(parse_fault_spec("").any());
  EXPECT_EQ(to_fault_spec(FaultConfig{}), "none");
  EXPECT_EQ(parse_fault_spec("clock_step=1s:-20ms").clock_step_ns, -20 * kMs);
  EXPECT_EQ(parse_duration_ns("1.5s"), 1'500'000'000);
  EXPECT_EQ(parse_duration_ns("300us"), 300'000);
  EXPECT_EQ(parse_duration_ns("2min"), 120 * kS);
}

TEST(FaultSpec, ErrorsNameTheItemAndWhatWasExpected) {
  auto message = [](const char* spec) {
    try {
      (void)parse_fault_spec(spec);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("loss=1.5").find("'loss=1.5'"), std::string::npos);
  EXPECT_NE(message("loss=1.5").find("[0, 1]"), std::string::npos);
  EXPECT_NE(message("delay=2").find("unit"), std::string::npos);
  EXPECT_NE(message("lose=0.1").find("one of the keys"), std::string::npos);
  EXPECT_NE(message("burst=5").find("N@PERIOD"), std::string::npos);
  EXPECT_NE(message("stop=40s").find("AT+LENGTH"), std::string::npos);
  EXPECT_NE(message("clock_step=60s").find("AT:"), std::string::npos);
  EXPECT_NE(message("delay=-2ms").find("delay_ns"), std::string::npos);
  EXPECT_NE(message("stop=1s+5s/2s").find("stop_for_ns"), std::string::npos);
  EXPECT_NE(message("loss").find("key=value"), std::string::npos);
}

TEST(FaultSpec, YamlVisitLoadsAndRejectsUnknownKeys) {
  FaultConfig c;
  core::apply_yaml(c, "loss: 0.2\ndelay_ns: 3000000\nclock_step_at_ns: 5\nclock_step_ns: -7\n",
                   "faults.yaml");
  EXPECT_DOUBLE_EQ(c.loss, 0.2);
  EXPECT_EQ(c.delay_ns, 3 * kMs);
  EXPECT_EQ(c.clock_step_ns, -7);
  EXPECT_THROW(core::apply_yaml(c, "los: 0.2\n", "faults.yaml"), core::ConfigError);
  FaultConfig bad;
  bad.loss = 2.0;
  EXPECT_THROW(FaultStage{bad}, std::invalid_argument);
}

TEST(FaultStage, AllOffIsATransparentPipe) {
  FaultStage stage(FaultConfig{});
  const auto out = run(stage, 400);
  ASSERT_EQ(out.size(), 400U);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const Bytes clean = sample_bytes(static_cast<uint32_t>(i) + 1000, out[i].publish_ns);
    EXPECT_EQ(out[i].bytes, std::vector<uint8_t>(clean.begin(), clean.end()));
    EXPECT_EQ(out[i].at_ns, out[i].publish_ns);  // polled every 1 ms on the publication grid
  }
  EXPECT_EQ(stage.stats().lost(), 0U);
  EXPECT_EQ(stage.stats().delivered, 400U);
}

TEST(FaultStage, RandomLossRateMatchesTheProbability) {
  FaultConfig c;
  c.loss = 0.1;
  c.seed = 11;
  FaultStage stage(c);
  const int n = 20000;
  const auto out = run(stage, n);
  const double expected = n * 0.9;
  const double sigma = std::sqrt(n * 0.1 * 0.9);
  EXPECT_NEAR(static_cast<double>(out.size()), expected, 5 * sigma);
  EXPECT_EQ(stage.stats().lost_random + out.size(), static_cast<uint64_t>(n));
  // Delivered in order, strictly increasing seq (loss only removes samples).
  for (std::size_t i = 1; i < out.size(); ++i) EXPECT_GT(out[i].state.seq, out[i - 1].state.seq);
}

TEST(FaultStage, BurstsLoseExactlyNConsecutiveSamplesPerPeriod) {
  FaultStage stage(parse_fault_spec("burst=7@1s"));
  const auto out = run(stage, 1000);  // 5 s → bursts at 1, 2, 3, 4 s
  EXPECT_EQ(stage.stats().lost_burst, 4U * 7U);
  std::vector<uint32_t> gaps;
  for (std::size_t i = 1; i < out.size(); ++i) {
    const uint32_t d = out[i].state.seq - out[i - 1].state.seq;
    if (d != 1) gaps.push_back(d - 1);
    if (d != 1) {
      const int64_t rel = out[i - 1].publish_ns + kPeriodNs - 1'000 * kS;
      EXPECT_EQ(rel % kS, 0) << "burst starts on the period";
    }
  }
  EXPECT_EQ(gaps, (std::vector<uint32_t>{7, 7, 7, 7}));
}

TEST(FaultStage, DelayAndJitterStayInsideTheirBoundsAndJitterReorders) {
  FaultStage stage(parse_fault_spec("delay=2ms,jitter=12ms,seed=3"));
  const auto out = run(stage, 2000);
  ASSERT_EQ(out.size(), 2000U);
  int overtakes = 0;
  int64_t min_lat = INT64_MAX;
  int64_t max_lat = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const int64_t lat = out[i].at_ns - out[i].publish_ns;
    min_lat = std::min(min_lat, lat);
    max_lat = std::max(max_lat, lat);
    if (i > 0 && out[i].state.seq < out[i - 1].state.seq) ++overtakes;
  }
  EXPECT_GE(min_lat, 2 * kMs);
  EXPECT_LE(max_lat, 2 * kMs + 12 * kMs + kMs);  // + the 1 ms poll grid
  EXPECT_GT(max_lat, 10 * kMs);                  // the jitter range is used
  EXPECT_GT(overtakes, 100);                     // jitter > period reorders
}

TEST(FaultStage, DuplicatesAreByteIdenticalSecondCopies) {
  FaultStage stage(parse_fault_spec("dup=0.05,seed=5"));
  const auto out = run(stage, 4000);
  const auto dups = stage.stats().duplicated;
  EXPECT_NEAR(static_cast<double>(dups), 200.0, 5 * std::sqrt(4000 * 0.05 * 0.95));
  EXPECT_EQ(out.size(), 4000U + dups);
  uint64_t marked = 0;
  for (std::size_t i = 1; i < out.size(); ++i) {
    if (!out[i].mark.duplicate) continue;
    ++marked;
    EXPECT_EQ(out[i].bytes, out[i - 1].bytes);
    EXPECT_EQ(out[i].mark.index, out[i - 1].mark.index);
  }
  EXPECT_EQ(marked, dups);
}

TEST(FaultStage, ReorderedSamplesArriveAfterLaterOnes) {
  FaultStage stage(parse_fault_spec("reorder=0.02,reorder_delay=12ms,seed=9"));
  const auto out = run(stage, 5000);
  ASSERT_EQ(out.size(), 5000U);
  const auto reordered = stage.stats().reordered;
  EXPECT_GT(reordered, 50U);
  uint64_t late = 0;
  for (std::size_t i = 1; i < out.size(); ++i) {
    if (out[i].mark.reordered) {
      EXPECT_LT(out[i].state.seq, out[i - 1].state.seq) << "a later sample overtook it";
      EXPECT_GE(out[i].at_ns - out[i].publish_ns, 12 * kMs);
      ++late;
    }
  }
  EXPECT_EQ(late, reordered);
}

TEST(FaultStage, CorruptionFlipsTruncatesOrExtendsAndTheCodecSeesIt) {
  FaultStage stage(parse_fault_spec("corrupt=0.2,seed=13"));
  const auto out = run(stage, 5000);
  ASSERT_EQ(out.size(), 5000U);
  const FaultStats& st = stage.stats();
  EXPECT_GT(st.corrupted_bit_flip, 200U);
  EXPECT_GT(st.corrupted_truncate, 200U);
  EXPECT_GT(st.corrupted_extend, 200U);
  uint64_t marked = 0;
  for (const auto& d : out) {
    const Bytes clean = sample_bytes(d.mark.index + 1000, d.publish_ns);
    const std::vector<uint8_t> clean_v(clean.begin(), clean.end());
    switch (d.mark.corrupt) {
      case CorruptKind::kNone:
        EXPECT_EQ(d.bytes, clean_v);
        EXPECT_TRUE(d.decoded);
        break;
      case CorruptKind::kBitFlip:
        ++marked;
        EXPECT_EQ(d.bytes.size(), clean_v.size());
        // 1–3 flips; an even number at the same bit can cancel, otherwise bytes differ.
        break;
      case CorruptKind::kTruncate:
        ++marked;
        EXPECT_LT(d.bytes.size(), clean_v.size());
        EXPECT_FALSE(d.decoded);
        break;
      case CorruptKind::kExtend:
        ++marked;
        EXPECT_GT(d.bytes.size(), clean_v.size());
        EXPECT_LE(d.bytes.size(), kFaultMaxBytes);
        EXPECT_FALSE(d.decoded);
        break;
    }
  }
  EXPECT_EQ(marked, st.corrupted());
}

TEST(FaultStage, StoppedPublisherIsSilentForTheSpanThenResumes) {
  FaultStage stage(parse_fault_spec("stop=2s+300ms/2s"));
  const auto out = run(stage, 1200);  // 6 s: stops at 2 s and 4 s
  EXPECT_EQ(stage.stats().lost_stopped, 2U * 60U);
  for (const auto& d : out) {
    const int64_t rel = d.publish_ns - 1'000 * kS;
    const bool in_stop = rel >= 2 * kS && (rel - 2 * kS) % (2 * kS) < 300 * kMs;
    EXPECT_FALSE(in_stop) << rel;
  }
}

TEST(FaultStage, RestartResetsTheSequenceCounter) {
  FaultStage stage(parse_fault_spec("restart=1s+100ms"));
  const auto out = run(stage, 400);
  EXPECT_EQ(stage.stats().restarts, 1U);
  EXPECT_EQ(stage.stats().lost_stopped, 20U);
  bool seen_reset = false;
  for (std::size_t i = 1; i < out.size(); ++i) {
    ASSERT_TRUE(out[i].decoded);
    if (out[i].state.seq < out[i - 1].state.seq) {
      EXPECT_FALSE(seen_reset);
      seen_reset = true;
      EXPECT_EQ(out[i].state.seq, 0U);
      EXPECT_GE(out[i].publish_ns - out[i - 1].publish_ns, 100 * kMs);
    } else {
      EXPECT_EQ(out[i].state.seq, out[i - 1].state.seq + 1);
    }
  }
  EXPECT_TRUE(seen_reset);
}

TEST(FaultStage, ClockStepMovesTheSenderStampsByTheStep) {
  FaultStage stage(parse_fault_spec("clock_step=1s:-50ms/1s"));
  const auto out = run(stage, 700);  // 3.5 s: steps at 1, 2, 3 s
  EXPECT_EQ(stage.stats().clock_steps, 3U);
  for (const auto& d : out) {
    const int64_t true_pub = 1'000 * kS + static_cast<int64_t>(d.mark.index) * kPeriodNs;
    const int64_t rel = true_pub - 1'000 * kS;
    const int64_t steps = rel < kS ? 0 : (rel - kS) / kS + 1;
    EXPECT_EQ(d.state.stamp_ns, true_pub - steps * 50 * kMs);
    EXPECT_EQ(d.publish_ns, true_pub - steps * 50 * kMs);
    EXPECT_EQ(d.at_ns, true_pub);  // delivery follows real time, not the stepped clock
  }
}

TEST(FaultStage, SameSeedSameDeliveriesOtherSeedOtherDeliveries) {
  const char* spec = "loss=0.05,dup=0.02,reorder=0.02,corrupt=0.05,jitter=3ms,burst=3@500ms";
  FaultConfig a = parse_fault_spec(spec);
  FaultStage s1(a);
  FaultStage s2(a);
  const auto o1 = run(s1, 3000);
  const auto o2 = run(s2, 3000);
  ASSERT_EQ(o1.size(), o2.size());
  for (std::size_t i = 0; i < o1.size(); ++i) {
    EXPECT_EQ(o1[i].bytes, o2[i].bytes);
    EXPECT_EQ(o1[i].at_ns, o2[i].at_ns);
  }
  // reset() replays the same stream.
  s1.reset();
  const auto o3 = run(s1, 3000);
  ASSERT_EQ(o3.size(), o1.size());
  EXPECT_EQ(o3.back().bytes, o1.back().bytes);
  a.seed = 2;
  FaultStage s4(a);
  const auto o4 = run(s4, 3000);
  bool differs = o4.size() != o1.size();
  for (std::size_t i = 0; !differs && i < o1.size(); ++i) differs = o1[i].bytes != o4[i].bytes;
  EXPECT_TRUE(differs);
}

TEST(FaultStage, OverflowAndOversizeAreCountedNotUndefined) {
  FaultConfig c;
  c.delay_ns = 100 * kS;
  FaultStage stage(c);
  const Bytes b = sample_bytes(1, 0);
  for (std::size_t i = 0; i < kFaultMaxPending + 10; ++i) {
    stage.push(b, static_cast<int64_t>(i) * kPeriodNs);
  }
  EXPECT_EQ(stage.pending(), kFaultMaxPending);
  EXPECT_EQ(stage.stats().lost_overflow, 10U);
  std::array<uint8_t, kFaultMaxBytes + 1> big{};
  EXPECT_EQ(stage.push(big, 0), 0);
  EXPECT_EQ(stage.stats().lost_oversize, 1U);
}

TEST(FaultStage, PushAndPopAllocateNothing) {
  FaultStage stage(parse_fault_spec(
      "loss=0.05,dup=0.05,reorder=0.05,corrupt=0.1,jitter=4ms,delay=1ms,burst=3@100ms,"
      "stop=1s+50ms/1s,restart=2s+10ms/3s,clock_step=1s:+1ms/1s"));
  uint64_t sum = 0;
  test::AllocGuard guard;
  for (int i = 0; i < 4000; ++i) {
    const int64_t t = static_cast<int64_t>(i) * kPeriodNs;
    const Bytes b = sample_bytes(static_cast<uint32_t>(i), t);
    stage.push(b, t);
    stage.pop(t, [&](std::span<const uint8_t> bytes, int64_t) { sum += bytes.size(); });
  }
  EXPECT_EQ(guard.allocations(), 0);
  EXPECT_GT(sum, 0U);
}

TEST(FaultStage, WorksInFrontOfAnInprocChannel) {
  FaultStage stage(parse_fault_spec("loss=0.1,seed=4"));
  InprocChannel channel(3 * kMs);
  int received = 0;
  uint32_t last_seq = 0;
  for (int i = 0; i < 1000; ++i) {
    const int64_t t = static_cast<int64_t>(i) * kPeriodNs;
    const Bytes b = sample_bytes(static_cast<uint32_t>(i) + 1, t);
    stage.push(b, t);
    stage.pop(t, [&](std::span<const uint8_t> bytes, int64_t pub) { channel.publish(bytes, pub); });
    channel.deliver(t, [&](std::span<const uint8_t> bytes, int64_t) {
      MasterState s;
      ASSERT_TRUE(decode(bytes, s).ok());
      EXPECT_GT(s.seq, last_seq);
      last_seq = s.seq;
      ++received;
    });
  }
  // Every sample is delivered, lost in the stage, or still in flight in the channel.
  EXPECT_EQ(static_cast<uint64_t>(received) + stage.stats().lost_random +
                (channel.stats().published - channel.stats().delivered),
            1000U);
  EXPECT_NEAR(received, 900, 60);
}

}  // namespace
}  // namespace openmaster::link
