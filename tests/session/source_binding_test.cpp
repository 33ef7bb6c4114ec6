// One master-state source per hand (issue 18 item 6), on FollowerSide's transport path (offer()
// with the writer a sample came from, as FollowerDdsLink does): a second writer of valid master
// states — higher or lower sequence numbers, released then engaged — never reaches the adapter,
// is counted per writer, and holds the hand with second_source while it is present; the bound
// writer changes only through disable → enable, or when a silent console's identity comes back
// with a new writer (a restart); an identity off the allow-list never binds. The 1 kHz step with
// a second source allocates nothing.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "link/source_gate.hpp"
#include "live/live_commands.hpp"
#include "session/follower_side.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::session {
namespace {

constexpr int64_t kMs = 1'000'000;
const link::SampleSource kConsole{0x11, link::identity_hash("console-a"), true};
const link::SampleSource kIntruder{0x22, link::identity_hash("bare-peer"), true};

// One writer's stream for the right hand: released for `released` samples, then engaged;
// position offset `dx` plus a slow 1 cm sway (a follower that took it would move).
struct Stream {
  link::SampleSource source;
  uint32_t seq = 0;
  uint32_t released = 5;
  double dx = 0.0;
  uint32_t sent = 0;
  link::MasterState next(int64_t now) {
    link::MasterState ms;
    ms.stamp_ns = now;
    ms.seq = seq++;
    ms.side = link::Side::kRight;
    ms.clutch = sent >= released ? 1 : 0;
    ms.flags = link::master_flags::kAll;
    ms.position_W_m = {dx + 0.01 * std::sin(0.02 * sent), 0.0, 0.2};
    ++sent;
    return ms;
  }
};

class SourceBinding : public ::testing::Test {
 protected:
  SourceBinding()
      : side_(sim::FollowerWorldConfig{}, follower::FollowerConfig{},
              {.record_rate_hz = 500.0, .state_rate_hz = 0.0, .events = true}) {
    side_.set_source_gate({.presence_window_ns = 500 * kMs, .rebind_silence_ns = 500 * kMs});
    EXPECT_TRUE(side_.start(0));
  }
  // Runs `ms` milliseconds: every 5 ms each stream given sends one sample.
  void run(int ms, Stream* a, Stream* b = nullptr) {
    for (int k = 0; k < ms; ++k) {
      now_ += kMs;
      if (now_ % (5 * kMs) == 0) {
        for (Stream* s : {a, b}) {
          if (s != nullptr) side_.offer(0, s->next(now_), now_, now_, s->source);
        }
      }
      side_.step(now_);
      AdapterEventLine e;
      while (side_.events().try_pop(e)) {
        if (e.hand == 0 && e.state == link::AdapterState::kEngaged) ++engaged_events_;
      }
      const auto& ad = side_.arm(0).adapter();
      if (watch_ && side_.figures(0).rejected > 0) {  // from the other writer's first sample
        if (ad.state() == link::AdapterState::kEngaged) ++engaged_ticks_;
        if (ad.reason() == link::HoldReason::kSecondSource) ++second_source_ticks_;
      }
    }
  }
  const follower::EndpointAdapter& right() const { return side_.arm(0).adapter(); }
  uint64_t count_of(uint64_t writer, bool rejected) const {
    for (const auto& c : side_.source_gate(0).writers()) {
      if (c.writer == writer) return rejected ? c.rejected : c.accepted;
    }
    return 0;
  }
  void command(live::LiveCommandKind kind) {
    live::LiveCommand cmd;
    cmd.kind = kind;
    cmd.side = live::LiveSide::kRight;
    side_.apply_page_command(cmd, now_);
  }

  // The console drives the right hand engaged; then `intruder` publishes 1 s released, 1 s
  // engaged beside it: the hand never follows it and holds with second_source.
  void expect_intruder_never_moves_the_arm(Stream& intruder) {
    Stream console{kConsole, 0};
    run(500, &console);
    ASSERT_EQ(right().state(), link::AdapterState::kEngaged);
    ASSERT_EQ(side_.source_gate(0).bound_source().writer, kConsole.writer);
    const uint64_t engagements = side_.figures(0).engagements;
    watch_ = true;
    {
      openmaster::test::AllocGuard guard;  // the gate on the 1 kHz path allocates nothing
      run(2000, &console, &intruder);
      EXPECT_EQ(guard.allocations(), 0);
    }
    watch_ = false;
    EXPECT_EQ(right().state(), link::AdapterState::kFault);
    EXPECT_EQ(right().reason(), link::HoldReason::kSecondSource);
    EXPECT_TRUE(right().target().hold);
    // Held from the intruder's first sample on (the tick that drained it), for the whole 2 s.
    EXPECT_EQ(engaged_ticks_, 0);
    EXPECT_GE(second_source_ticks_, 1995);
    EXPECT_EQ(side_.figures(0).engagements, engagements);
    EXPECT_EQ(side_.source_gate(0).bound_source().writer, kConsole.writer);
    // Every intruder sample rejected and counted against its writer; the console's all taken.
    EXPECT_EQ(count_of(kIntruder.writer, true), intruder.sent);
    EXPECT_EQ(count_of(kIntruder.writer, false), 0U);
    EXPECT_EQ(side_.figures(0).rejected, intruder.sent);
    EXPECT_EQ(count_of(kConsole.writer, true), 0U);
    EXPECT_EQ(side_.figures(0).second_source_holds, 1U);
    // The intruder goes: after the presence window the console's own release and engage bring
    // the hand back (a fault's recovery: released first).
    console.released = console.sent + 160;  // the operator releases for 0.8 s, then engages
    run(1200, &console);
    EXPECT_EQ(right().state(), link::AdapterState::kEngaged);
    EXPECT_EQ(side_.source_gate(0).bound_source().writer, kConsole.writer);
    EXPECT_EQ(side_.source_gate(0).binds(), 1U);
  }

  FollowerSide side_;
  int64_t now_ = 0;
  bool watch_ = false;
  int engaged_ticks_ = 0, second_source_ticks_ = 0, engaged_events_ = 0;
};

TEST_F(SourceBinding, SecondWriterWithHigherSequenceNumbersNeverMovesTheArm) {
  Stream intruder{kIntruder, 1'000'000, 200, 0.05};
  expect_intruder_never_moves_the_arm(intruder);
  EXPECT_EQ(right().resyncs(), 0U) << "the intruder's sequence never reached the adapter";
}

TEST_F(SourceBinding, SecondWriterWithLowerSequenceNumbersIsReportedNotSilentlyDropped) {
  Stream intruder{kIntruder, 0, 200, 0.05};
  expect_intruder_never_moves_the_arm(intruder);
  EXPECT_EQ(right().dropped_samples(), 0U) << "rejected by the gate, not dropped as old";
}

TEST_F(SourceBinding, TheBoundSourceChangesOnlyThroughDisableThenEnable) {
  Stream console{kConsole, 0};
  run(500, &console);
  ASSERT_EQ(right().state(), link::AdapterState::kEngaged);
  // The console falls silent; another console (another identity) publishes: rejected, held.
  Stream other{kIntruder, 0, 400, 0.05};
  watch_ = true;
  run(3000, &other);
  watch_ = false;
  EXPECT_EQ(engaged_ticks_, 0);
  EXPECT_EQ(right().state(), link::AdapterState::kFault);
  EXPECT_EQ(right().reason(), link::HoldReason::kSecondSource);
  EXPECT_EQ(side_.source_gate(0).bound_source().writer, kConsole.writer);
  EXPECT_EQ(count_of(kIntruder.writer, true), other.sent);
  // disable → enable (the page's commands): the next writer binds; it is released, then engages.
  command(live::LiveCommandKind::kDisable);
  EXPECT_FALSE(side_.source_gate(0).bound());
  command(live::LiveCommandKind::kEngage);  // the follower's "engage" enables the adapter
  other.released = other.sent + 20;
  run(400, &other);
  EXPECT_EQ(side_.source_gate(0).bound_source().writer, kIntruder.writer);
  EXPECT_EQ(right().state(), link::AdapterState::kEngaged);
  EXPECT_GE(count_of(kIntruder.writer, false), 60U);
  // The first console comes back: now it is the second source.
  run(100, &console, &other);
  EXPECT_EQ(right().reason(), link::HoldReason::kSecondSource);
  EXPECT_EQ(side_.source_gate(0).bound_source().writer, kIntruder.writer);
}

TEST_F(SourceBinding, ARestartedConsoleOfTheSameIdentityIsReboundOnlyAfterItsOldWriterFellSilent) {
  Stream console{kConsole, 0};
  run(500, &console);
  ASSERT_EQ(right().state(), link::AdapterState::kEngaged);
  // The same identity from another writer while the bound writer still publishes: a second
  // source (two consoles configured with one name), not a restart.
  Stream twin{{0x33, kConsole.identity, true}, 0, 5, 0.05};
  run(200, &console, &twin);
  EXPECT_EQ(right().reason(), link::HoldReason::kSecondSource);
  EXPECT_EQ(side_.source_gate(0).bound_source().writer, kConsole.writer);
  // The bound writer dies; after 0.5 s of silence (and the twin's presence window) the same
  // identity's new writer takes over: released first, then engaged.
  run(600, nullptr);
  Stream restarted{{0x44, kConsole.identity, true}, 0, 40};
  run(600, &restarted);
  EXPECT_EQ(side_.source_gate(0).bound_source().writer, 0x44U);
  EXPECT_EQ(side_.source_gate(0).rebinds(), 1U);
  EXPECT_EQ(right().state(), link::AdapterState::kEngaged);
}

TEST_F(SourceBinding, AConsoleOffTheAllowListNeverBinds) {
  Stream unlisted{{0x55, link::identity_hash("unlisted"), false}, 0};
  watch_ = true;
  run(1000, &unlisted);
  watch_ = false;
  EXPECT_EQ(engaged_ticks_, 0);
  EXPECT_FALSE(side_.source_gate(0).bound());
  EXPECT_EQ(count_of(0x55, true), unlisted.sent);
  EXPECT_NE(right().state(), link::AdapterState::kEngaged);
  // A listed console then binds and drives.
  Stream listed{kConsole, 0};
  run(500, &listed, &unlisted);
  EXPECT_EQ(side_.source_gate(0).bound_source().writer, kConsole.writer);
  // ... and the unlisted writer beside it is a second source: the hand holds.
  EXPECT_EQ(right().reason(), link::HoldReason::kSecondSource);
}

TEST_F(SourceBinding, SamplesWithoutAWriterAreAppliedAsBefore) {
  Stream plain{{}, 0};
  run(500, &plain);
  EXPECT_EQ(right().state(), link::AdapterState::kEngaged);
  EXPECT_FALSE(side_.source_gate(0).bound());
  EXPECT_EQ(side_.figures(0).rejected, 0U);
}

}  // namespace
}  // namespace openmaster::session
