// The patient-side adapter's specified response to each link fault (docs/safety.md), with the
// real wire path: console samples → encode → link::FaultStage → decode → EndpointAdapter, an
// ideal kinematic follower (the measured tip is the last non-hold target) and a 1 kHz tick.
//
//   stale stream      → hold at the measured tip within 20 ms of the last sample (18 ms + tick)
//   recovery          → no target jump: Fault(kNeedsReengage) until the clutch is released and
//                       pressed again; the new engagement anchors at the held tip
//   duplicates/reorder→ dropped (counted); the target always comes from the newest sample
//   corrupted payload → rejected with a reason (counted), hold, re-engagement needed; a corrupted
//                       payload that still decodes never moves the target more than s·max_jump
//   bursts            → ≤ max_lost_samples lost: keep following; more: hold
//   publisher restart → hold (stale, then the reset seq looks old and is dropped) until an
//                       unbroken run of kResyncSamples restarted samples is adopted as a new
//                       stream; then re-engagement is required (no jump), no disable/enable
//   clock step        → no effect on following (staleness uses the receiver's clock)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "core/se3.hpp"
#include "follower/endpoint_adapter.hpp"
#include "link/codec.hpp"
#include "link/fault_stage.hpp"

namespace openmaster::follower {
namespace {

using core::Vec3;
using link::AdapterState;
using link::HoldReason;
constexpr int64_t kMs = 1'000'000;
constexpr int64_t kPeriodNs = 5 * kMs;
constexpr uint32_t kSeqBase = 5000;

Vec3 tip_of(const link::ToolTarget& t) { return Vec3(t.tip_F_m[0], t.tip_F_m[1], t.tip_F_m[2]); }

// Console tool point for sample k (sinusoid, 3 cm amplitude at 0.5 Hz: 0.5 mm per sample).
Vec3 master_at(uint32_t k) {
  const double t = static_cast<double>(k) * 0.005;
  return Vec3(0.10 + 0.03 * std::sin(2 * std::numbers::pi * 0.5 * t), 0.20,
              0.30 + 0.01 * std::sin(2 * std::numbers::pi * 0.3 * t));
}

class Rig {
 public:
  explicit Rig(const link::FaultConfig& fault_config)
      : adapter_(link::Side::kRight, cfg_, arm_), stage_(fault_config) {
    adapter_.set_measured(tip_, 0.0);
    adapter_.enable(now_);
    release_until_ns = now_ + 30 * kMs;  // engaging needs a released sample first
  }

  // Operator policy: clutch pressed unless `release_until_ns` is in the future. With
  // auto_reengage the operator answers a fault by releasing for 30 ms and pressing again.
  bool auto_reengage = true;
  int64_t release_until_ns = 0;

  // Runs for `duration_ns` of simulated time at 1 ms resolution.
  void run(int64_t duration_ns) {
    const int64_t end = now_ + duration_ns;
    while (now_ < end) step();
  }

  void step() {
    now_ += kMs;
    if ((now_ - t0_) % kPeriodNs == 0) publish();
    stage_.pop(now_, [&](std::span<const uint8_t> bytes, int64_t) { receive(bytes); });
    const auto before = adapter_.state();
    adapter_.tick(now_);
    if (before != AdapterState::kFault && adapter_.state() == AdapterState::kFault) on_fault();
    // The operator reads "re-engage required" and releases the clutch again.
    if (auto_reengage && adapter_.state() == AdapterState::kFault &&
        adapter_.reason() == HoldReason::kNeedsReengage && now_ >= release_until_ns) {
      release_until_ns = now_ + 30 * kMs;
    }
    plant();
  }

  // Delivers one sample straight to the adapter, bypassing the stage.
  void inject(const link::MasterState& s) {
    std::array<uint8_t, link::kMasterStateWireSize> b{};
    link::encode(s, b);
    receive(b);
  }
  [[nodiscard]] uint32_t next_seq() const { return kSeqBase + k_; }

  void publish() {
    link::MasterState s;
    s.stamp_ns = now_;
    s.seq = kSeqBase + k_;
    s.side = link::Side::kRight;
    s.clutch = now_ < release_until_ns ? 0 : 1;
    s.flags = link::master_flags::kAll;
    const Vec3 p = master_at(k_);
    s.position_W_m = {p.x(), p.y(), p.z()};
    std::array<uint8_t, link::kMasterStateWireSize> b{};
    link::encode(s, b);
    stage_.push(b, now_);
    ++k_;
  }

  void receive(std::span<const uint8_t> bytes) {
    link::MasterState s;
    const link::DecodeStatus st = link::decode(bytes, s);
    if (!st.ok()) {
      ++decode_errors[link::decode_error_name(st.error)];
      const auto before = adapter_.state();
      adapter_.on_decode_error(now_);
      if (before != AdapterState::kFault) on_fault();
      return;
    }
    const auto before = adapter_.state();
    const Vec3 tip_before = tip_of(adapter_.target());
    const bool hold_before = adapter_.target().hold;
    const AdapterEvent ev = adapter_.on_master_state(s, now_);
    if (ev == AdapterEvent::kDropped) ++dropped;
    if (adapter_.resyncs() != resyncs_seen_) {
      // A new stream was adopted: "never backwards" restarts from its first sample.
      resyncs_seen_ = adapter_.resyncs();
      have_target_seq_ = false;
    }
    if (before != AdapterState::kFault && adapter_.state() == AdapterState::kFault) on_fault();
    if (ev == AdapterEvent::kEngaged) {
      ++engagements;
      if (fault_pending_since_ >= 0) {
        max_recovery_ns = std::max(max_recovery_ns, now_ - fault_pending_since_);
        fault_pending_since_ = -1;
      }
      anchor_seq_ = s.seq;
      anchor_tip_ = tip_;
      // No jump at engagement: the first target is within one sample's motion of the held tip.
      max_engage_jump_m =
          std::max(max_engage_jump_m, (tip_of(adapter_.target()) - tip_before).norm());
    }
    const link::ToolTarget& t = adapter_.target();
    if (!t.hold) {
      // Never backwards: targets come from ever newer samples …
      if (have_target_seq_) {
        EXPECT_GE(static_cast<int32_t>(t.source_seq - last_target_seq_), 0);
      }
      have_target_seq_ = true;
      last_target_seq_ = t.source_seq;
      // … and each is exactly Eq. 4 of its own sample (nothing stale or mixed in).
      if (check_eq4 && s.seq == t.source_seq) {
        const Vec3 want = anchor_tip_ + adapter_.scale() * (master_at(t.source_seq - kSeqBase) -
                                                            master_at(anchor_seq_ - kSeqBase));
        max_eq4_error_m = std::max(max_eq4_error_m, (tip_of(t) - want).norm());
      }
      if (!hold_before)
        max_target_step_m = std::max(max_target_step_m, (tip_of(t) - tip_before).norm());
    }
  }

  void on_fault() {
    ++faults;
    ++fault_reasons[link::hold_reason_name(adapter_.reason())];
    fault_at_ns.push_back(now_);
    fault_tip_ = tip_;
    if (fault_pending_since_ < 0) fault_pending_since_ = now_;
    if (auto_reengage) release_until_ns = now_ + 30 * kMs;
  }

  // Ideal follower: the tip goes where a non-hold target says; a hold keeps it still.
  void plant() {
    const link::ToolTarget& t = adapter_.target();
    if (adapter_.state() == AdapterState::kFault) {
      max_fault_drift_m = std::max(max_fault_drift_m, (tip_ - fault_tip_).norm());
      EXPECT_TRUE(t.hold);
    }
    if (!t.hold) tip_ = tip_of(t);
    adapter_.set_measured(tip_, 0.0);
  }

  EndpointAdapter& adapter() { return adapter_; }
  link::FaultStage& stage() { return stage_; }
  [[nodiscard]] int64_t now() const { return now_; }
  [[nodiscard]] int64_t t0() const { return t0_; }
  [[nodiscard]] const Vec3& tip() const { return tip_; }

  std::map<std::string, int> decode_errors;
  std::map<std::string, int> fault_reasons;
  std::vector<int64_t> fault_at_ns;
  int faults = 0;
  int dropped = 0;
  int engagements = 0;
  bool check_eq4 = true;
  double max_eq4_error_m = 0.0;
  double max_engage_jump_m = 0.0;
  double max_target_step_m = 0.0;
  double max_fault_drift_m = 0.0;
  int64_t max_recovery_ns = 0;
  // Time the adapter has been waiting to re-engage (0 when engaged).
  [[nodiscard]] int64_t unrecovered_ns() const {
    return fault_pending_since_ < 0 ? 0 : now_ - fault_pending_since_;
  }

 private:
  int64_t fault_pending_since_ = -1;
  uint32_t resyncs_seen_ = 0;
  AdapterConfig cfg_;
  ArmConfig arm_;
  EndpointAdapter adapter_;
  link::FaultStage stage_;
  int64_t t0_ = 1'000'000 * kMs;
  int64_t now_ = t0_;
  uint32_t k_ = 0;
  Vec3 tip_{0.5545, 0.0, 0.2245};
  Vec3 fault_tip_ = Vec3::Zero();
  bool have_target_seq_ = false;
  uint32_t last_target_seq_ = 0;
  uint32_t anchor_seq_ = kSeqBase;
  Vec3 anchor_tip_ = Vec3::Zero();
};

constexpr double kOneSampleFollower_m = 0.0006 / 3.0;  // ≥ one sample of master motion · s

// The most the follower target can move between two accepted samples when every accepted
// sample is genuine: the console point of master_at() moves at most
// |ṗ| ≤ √((0.03·2π·0.5)² + (0.01·2π·0.3)²) = 0.0961 m/s, i.e. 0.480 mm per 5-ms sample, × s;
// a step spans up to max_lost_samples + 1 sample periods (lost samples are ridden through).
double max_genuine_step_m(const AdapterConfig& ac) {
  const double v_max_m_s =
      std::hypot(0.03 * 2 * std::numbers::pi * 0.5, 0.01 * 2 * std::numbers::pi * 0.3);
  return v_max_m_s * 0.005 * ac.scale * (ac.max_lost_samples + 1);
}

TEST(FaultResponse, StaleStreamHoldsWithin20msAndRecoveryNeedsReengagement) {
  Rig rig(link::parse_fault_spec("stop=1s+400ms"));
  rig.auto_reengage = false;  // the operator keeps the clutch pressed through the outage
  rig.run(995 * kMs);
  ASSERT_EQ(rig.adapter().state(), AdapterState::kEngaged);
  const Vec3 tip_before = rig.tip();
  // Step through the outage 1 ms at a time and time the hold.
  int64_t hold_at = -1;
  while (rig.now() < rig.t0() + 1'400 * kMs) {
    rig.step();
    if (hold_at < 0 && rig.adapter().state() == AdapterState::kFault) hold_at = rig.now();
  }
  ASSERT_GT(hold_at, 0);
  // The stage's t = 0 is the first sample (t0 + 5 ms): the last one before the stop is at
  // t0 + 1000 ms.
  const int64_t last_sample = rig.t0() + 1'000 * kMs;
  EXPECT_LE(hold_at - last_sample, 19 * kMs) << "hold within the 18 ms window + the 1 ms tick";
  EXPECT_GT(hold_at - last_sample, 18 * kMs - kMs) << "no premature hold";
  EXPECT_EQ(rig.fault_reasons["stale stream"], 1);
  EXPECT_LT((rig.tip() - tip_before).norm(), kOneSampleFollower_m * 5);
  EXPECT_EQ(rig.max_fault_drift_m, 0.0);
  // Stream back, clutch still pressed: the master moved during the outage, the follower must
  // not jump to it.
  rig.run(300 * kMs);
  EXPECT_EQ(rig.adapter().state(), AdapterState::kFault);
  EXPECT_EQ(rig.adapter().reason(), HoldReason::kNeedsReengage);
  EXPECT_EQ(rig.max_fault_drift_m, 0.0);
  // Release and press again: re-engages at the held tip, no jump.
  rig.release_until_ns = rig.now() + 30 * kMs;
  rig.run(200 * kMs);
  EXPECT_EQ(rig.adapter().state(), AdapterState::kEngaged);
  EXPECT_EQ(rig.engagements, 2);
  EXPECT_LT(rig.max_engage_jump_m, kOneSampleFollower_m);
  EXPECT_LT(rig.max_eq4_error_m, 1e-12);
}

TEST(FaultResponse, DuplicatesAndReordersNeverMoveTheFollowerBackwards) {
  Rig rig(link::parse_fault_spec("dup=0.05,reorder=0.05,reorder_delay=12ms,jitter=3ms,seed=21"));
  rig.run(20'000 * kMs);
  const auto& st = rig.stage().stats();
  EXPECT_GT(st.duplicated, 100U);
  EXPECT_GT(st.reordered, 100U);
  // Every duplicate and every overtaken sample was dropped, none moved the target.
  EXPECT_GE(static_cast<uint64_t>(rig.dropped), st.duplicated);
  EXPECT_EQ(static_cast<uint32_t>(rig.dropped), rig.adapter().dropped_samples());
  EXPECT_EQ(rig.faults, 0) << "duplicates and reorders alone are not a fault";
  EXPECT_EQ(rig.adapter().state(), AdapterState::kEngaged);
  EXPECT_LT(rig.max_eq4_error_m, 1e-12);
  EXPECT_LT(rig.max_target_step_m, 4 * kOneSampleFollower_m);  // a reorder skips ≤ 3 samples
}

TEST(FaultResponse, CorruptedPayloadsAreCountedDroppedWithAReasonAndNeverJump) {
  Rig rig(link::parse_fault_spec("corrupt=0.01,seed=33"));
  rig.check_eq4 = false;  // a flip that still decodes changes the sample itself
  rig.run(30'000 * kMs);
  const auto& st = rig.stage().stats();
  ASSERT_GT(st.corrupted(), 40U);
  int rejected = 0;
  for (const auto& [name, n] : rig.decode_errors) rejected += n;
  // Wrong sizes are always rejected as such.
  EXPECT_EQ(rig.decode_errors["wrong size"],
            static_cast<int>(st.corrupted_truncate + st.corrupted_extend))
      << "decode error names seen: " << rig.decode_errors.size();
  EXPECT_GE(rejected, static_cast<int>(st.corrupted_truncate + st.corrupted_extend));
  EXPECT_LE(rejected, static_cast<int>(st.corrupted()));
  // Each rejection is a hold with reason decode_error (or the operator was already released).
  EXPECT_GE(rig.fault_reasons["malformed sample"], 1);
  EXPECT_EQ(rig.max_fault_drift_m, 0.0);
  // Flips that still decode (the wire format has no checksum) must not move the target beyond
  // what genuine motion could: the jump limit s·max_jump·(max_lost + 1) = 20 mm is only the
  // last line. Bound: (max_lost + 1) samples of the fastest master motion × s = 0.480 mm;
  // measured 0.174 mm for this seed (margin 2.8×).
  const AdapterConfig ac;
  EXPECT_DOUBLE_EQ(rig.adapter().scale(), ac.scale);
  EXPECT_LE(rig.max_target_step_m, max_genuine_step_m(ac));
  EXPECT_LT(rig.max_engage_jump_m, kOneSampleFollower_m);
  // After every fault the operator re-engaged without restarting anything, within the 30 ms
  // release plus a few samples (unless the next fault came first).
  EXPECT_LT(rig.max_recovery_ns, 200 * kMs);
  EXPECT_LT(rig.unrecovered_ns(), 200 * kMs);
  std::printf("corrupt: %llu corrupted, %d rejected, %d faults, max accepted step %.3g m\n",
              static_cast<unsigned long long>(st.corrupted()), rejected, rig.faults,
              rig.max_target_step_m);
}

TEST(FaultResponse, BurstsWithinTheGapLimitAreRiddenThroughLongerOnesHold) {
  {
    Rig rig(link::parse_fault_spec("burst=2@1s"));
    rig.run(10'000 * kMs);
    EXPECT_EQ(rig.faults, 0);
    EXPECT_EQ(rig.adapter().lost_samples(), 2U * 9U);
    EXPECT_LT(rig.max_eq4_error_m, 1e-12);
  }
  {
    Rig rig(link::parse_fault_spec("burst=6@1s"));
    rig.run(10'000 * kMs);
    EXPECT_EQ(rig.faults, 9);  // every burst (30 ms of silence) holds
    EXPECT_EQ(rig.fault_reasons["stale stream"] + rig.fault_reasons["sequence gap"], 9);
    EXPECT_EQ(rig.max_fault_drift_m, 0.0);
    EXPECT_EQ(rig.engagements, 10);  // the first and one after each burst
    EXPECT_LT(rig.max_recovery_ns, 100 * kMs);
    EXPECT_LT(rig.max_engage_jump_m, kOneSampleFollower_m);
  }
}

TEST(FaultResponse, RandomLossAtOnePercentKeepsFollowingAndHoldsOnlyOnLongGaps) {
  Rig rig(link::parse_fault_spec("loss=0.01,delay=2ms,jitter=1ms,seed=8"));
  rig.run(30'000 * kMs);
  EXPECT_GT(rig.stage().stats().lost_random, 40U);
  // Three in a row at 1 % is ~1e-6 per sample: for this seed no hold occurs in 6000 samples.
  EXPECT_EQ(rig.faults, 0);
  EXPECT_LT(rig.max_eq4_error_m, 1e-12);
}

TEST(FaultResponse, RestartedPublisherHoldsThenResynchronisesAndNeedsReengagement) {
  Rig rig(link::parse_fault_spec("restart=2s+100ms"));
  rig.auto_reengage = false;
  rig.check_eq4 = false;
  rig.run(2'090 * kMs);
  // During the 100 ms silence the hand goes stale and holds.
  EXPECT_EQ(rig.adapter().state(), AdapterState::kFault);
  EXPECT_EQ(rig.adapter().reason(), HoldReason::kStale);
  ASSERT_EQ(rig.fault_at_ns.size(), 1U);
  EXPECT_LE(rig.fault_at_ns[0] - (rig.t0() + 2'000 * kMs), 19 * kMs);
  // The restarted publisher counts from 0: its first kResyncSamples − 1 samples look old and are
  // dropped; the next one completes an unbroken run and the new stream is adopted.
  rig.run(200 * kMs);
  EXPECT_EQ(rig.adapter().resyncs(), 1U);
  EXPECT_EQ(rig.dropped, static_cast<int>(EndpointAdapter::kResyncSamples) - 1);
  // The operator still holds the clutch: the hand stays held, asking for re-engagement.
  EXPECT_EQ(rig.adapter().state(), AdapterState::kFault);
  EXPECT_EQ(rig.adapter().reason(), HoldReason::kNeedsReengage);
  EXPECT_EQ(rig.max_fault_drift_m, 0.0);
  EXPECT_LT(rig.adapter().target().source_seq, 100U);  // from the restarted stream
  // Release and press again: engaged on the new stream, anchored at the held tip.
  rig.release_until_ns = rig.now() + 30 * kMs;
  rig.run(200 * kMs);
  EXPECT_EQ(rig.adapter().state(), AdapterState::kEngaged);
  EXPECT_EQ(rig.engagements, 2);
  EXPECT_LT(rig.max_engage_jump_m, kOneSampleFollower_m);
}

TEST(FaultResponse, RestartWithoutSilenceWhileEngagedFaultsBeforeFollowingTheNewStream) {
  // A publisher that restarts faster than the stale window: the engaged hand must not follow
  // the new stream across the restart (its anchors belong to the old one).
  Rig rig(link::FaultConfig{});
  rig.auto_reengage = false;
  rig.check_eq4 = false;
  rig.run(1'000 * kMs);
  ASSERT_EQ(rig.adapter().state(), AdapterState::kEngaged);
  const Vec3 tip_at_restart = rig.tip();
  for (uint32_t k = 0; k < EndpointAdapter::kResyncSamples; ++k) {
    link::MasterState s;
    s.stamp_ns = rig.now();
    s.seq = k;  // counts from 0 again
    s.clutch = 1;
    s.flags = link::master_flags::kAll;
    const Vec3 p = master_at(3000 + 40 * k);  // somewhere else entirely
    s.position_W_m = {p.x(), p.y(), p.z()};
    rig.inject(s);
    EXPECT_EQ(rig.tip(), tip_at_restart) << "sample " << k;
  }
  EXPECT_EQ(rig.adapter().resyncs(), 1U);
  EXPECT_EQ(rig.adapter().state(), AdapterState::kFault);
  EXPECT_EQ(rig.adapter().reason(), HoldReason::kSequenceGap);
  EXPECT_TRUE(rig.adapter().target().hold);
}

TEST(FaultResponse, DuplicatesAndReordersNeverFormAResyncRun) {
  // Old samples delivered again, even many of them, never make a run of kResyncSamples
  // consecutive seqs unless they are replayed in order: only dropped, the stream is kept.
  Rig rig(link::parse_fault_spec("dup=0.2,reorder=0.2,delay=1ms,jitter=3ms,seed=11"));
  rig.check_eq4 = false;
  rig.run(10'000 * kMs);
  EXPECT_GT(rig.dropped, 200);
  EXPECT_EQ(rig.adapter().resyncs(), 0U);
  EXPECT_EQ(rig.adapter().state(), AdapterState::kEngaged);
}

TEST(FaultResponse, ACorruptedSequenceNumberThatDecodesHoldsThenResynchronises) {
  // The wire format has no checksum (docs/safety.md): a flip in a high seq bit decodes fine and
  // makes every later genuine sample look old. The adapter holds (stale), then adopts the
  // genuine stream after an unbroken run and asks for re-engagement.
  Rig rig(link::FaultConfig{});
  rig.auto_reengage = false;
  rig.check_eq4 = false;
  rig.run(1'000 * kMs);
  ASSERT_EQ(rig.adapter().state(), AdapterState::kEngaged);
  link::MasterState bad;
  bad.stamp_ns = rig.now();
  bad.seq = rig.next_seq() + (1U << 20);
  bad.clutch = 1;
  bad.flags = link::master_flags::kAll;
  const Vec3 p = master_at(rig.next_seq() - kSeqBase - 1);
  bad.position_W_m = {p.x(), p.y(), p.z()};
  rig.inject(bad);
  rig.run(500 * kMs);
  EXPECT_EQ(rig.adapter().resyncs(), 1U);
  EXPECT_EQ(rig.adapter().state(), AdapterState::kFault);
  EXPECT_EQ(rig.adapter().reason(), HoldReason::kNeedsReengage);
  EXPECT_EQ(rig.max_fault_drift_m, 0.0);
  rig.release_until_ns = rig.now() + 30 * kMs;
  rig.run(200 * kMs);
  EXPECT_EQ(rig.adapter().state(), AdapterState::kEngaged);
  EXPECT_LT(rig.max_engage_jump_m, kOneSampleFollower_m);
}

TEST(FaultResponse, SenderClockStepsDoNotDisturbFollowing) {
  Rig rig(link::parse_fault_spec("clock_step=1s:-50ms/1s"));
  rig.run(5'000 * kMs);
  EXPECT_EQ(rig.stage().stats().clock_steps, 4U);
  EXPECT_EQ(rig.faults, 0);
  EXPECT_LT(rig.max_eq4_error_m, 1e-12);
  EXPECT_EQ(rig.adapter().target().source_stamp_ns, rig.adapter().target().stamp_ns - 4 * 50 * kMs);
}

TEST(FaultResponse, AllFaultsTogetherStaySafe) {
  Rig rig(link::parse_fault_spec(
      "loss=0.01,burst=5@3s,delay=2ms,jitter=1ms,dup=0.01,reorder=0.01,corrupt=0.005,"
      "stop=7s+500ms/10s,clock_step=6s:+50ms,seed=3"));
  rig.check_eq4 = false;
  rig.run(30'000 * kMs);
  std::printf(
      "all faults: %d faults, %u stream resyncs, max recovery %.0f ms, max accepted step %.4g m\n",
      rig.faults, rig.adapter().resyncs(), static_cast<double>(rig.max_recovery_ns) / 1e6,
      rig.max_target_step_m);
  EXPECT_GT(rig.faults, 5);
  EXPECT_EQ(rig.max_fault_drift_m, 0.0);
  // Accepted steps (losses, bursts, reorders, decodable corruptions): bound (max_lost + 1)
  // samples of the fastest master motion × s = 0.480 mm, measured 0.319 mm (margin 1.5×); the
  // adapter's own jump limit (20 mm) would let a decodable corruption through unseen.
  const AdapterConfig ac;
  EXPECT_DOUBLE_EQ(rig.adapter().scale(), ac.scale);
  EXPECT_LE(rig.max_target_step_m, max_genuine_step_m(ac));
  EXPECT_LT(rig.max_engage_jump_m, kOneSampleFollower_m);
  EXPECT_LT(rig.max_recovery_ns, 600 * kMs);  // a 500 ms stop is the longest outage
  EXPECT_LT(rig.unrecovered_ns(), 600 * kMs)
      << link::hold_reason_name(rig.adapter().reason()) << " dropped " << rig.dropped;
}

}  // namespace
}  // namespace openmaster::follower
