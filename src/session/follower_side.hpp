#pragma once
// FollowerSide: the patient side as one object — the simulated dual-FR3 platform, both
// follower::FollowerArm (endpoint adapter + RCM controller), its recording (channels.hpp), its
// FollowerState output and its adapter events.
//
//   session::FollowerSide side(world_config, follower_config, options);
//   side.start(now);
//   in-process:  side.on_master_state(hand, wire_bytes, publish_ns, now);   // decode + apply
//   over DDS:    side.offer(hand, state, receive_ns, published_ns);  // transport thread → ring
//   every 1 ms:  side.step(now);   // drain rings, step arms, record, events, advance platform
//   leaving scope (or stop()): both adapters disabled, the follower holds.
//
// The 1 kHz path (step, on_master_state, offer) never allocates, prints or blocks: adapter
// transitions go into a lock-free ring (events()) that an EventPrinter thread formats and
// prints; FollowerState goes into another (poll_state()) for the transport's publisher thread.
//
// Event lines (one per adapter transition, for logs and tests):
//   event t_s=<since start> hand=<right|left> state=<disabled|released|engaged|fault>
//         reason=<hold reason, spaces as _> since_rx_ms=<since the last sample arrived>
//         since_valid_ms=<since the tick that applied the last valid sample, or enabled the
//         adapter (its stale window runs on this)> tick_gap_ms=<since the previous cycle's tick>
//         late_ms=<the loop's lateness since the last sample arrived: how much later than one
//         period after its arrival it was applied, plus the worst wake-up of any cycle since>
//         jump_mm=<target change at this tick> resyncs=<new streams adopted>
//         source=<bound writer's DDS publication handle, hex; 0: none> rejected=<samples of
//         other writers rejected so far>
//   and, with an external endpoint only (the built-in simulated FR3's lines are unchanged):
//         endpoint=<follower::endpoint_fault_name: why the endpoint holds; none>
//         cause_ms=<since the endpoint fault's cause arose: the newest valid feedback's
//         arrival (stale), the bad sample's arrival (malformed), the first divergent cycle;
//         0 without a cause> at_ns=<the cycle's time, CLOCK_MONOTONIC ns>
// A line is also printed when the bound writer changes (bound after enable, or re-bound to a
// restarted console of the same identity).
// With ticks on time (late_ms ~ 0), a stale stream holds at since_valid_ms in (18, 19] and
// since_rx_ms <= 20; a late OS wake-up adds at most late_ms to the wall-clock figure.

#include <array>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <thread>

#include "core/spsc_ring.hpp"
#include "follower/follower_arm.hpp"
#include "follower/follower_config.hpp"
#include "link/source_gate.hpp"
#include "live/live_commands.hpp"
#include "session/channels.hpp"
#include "session/page_control.hpp"
#include "session/session_recorder.hpp"
#include "sim/follower_world.hpp"

namespace openmaster::session {

inline constexpr int64_t kFollowerPeriodNs = 1'000'000;  // 1 kHz

// The follower-τ override of the session commands: < 0 keeps the config, 0 = fast response,
// > 0 = first-order response with this time constant, s.
void apply_follower_tau(follower::FollowerConfig& config, double tau_s);

struct AdapterEventLine {
  int64_t t_ns = 0;  // since start()
  int hand = 0;
  link::AdapterState state = link::AdapterState::kDisabled;
  link::HoldReason reason = link::HoldReason::kNone;
  double since_rx_ms = -1.0, since_valid_ms = 0.0, tick_gap_ms = 0.0, late_ms = 0.0;
  double jump_mm = 0.0;
  uint32_t resyncs = 0;
  uint64_t source = 0;    // bound writer (publication handle), 0: none
  uint64_t rejected = 0;  // samples of other writers rejected so far
  bool external = false;  // an external endpoint: the endpoint fields below are printed
  follower::EndpointFault endpoint = follower::EndpointFault::kNone;
  double cause_ms = 0.0;
  int64_t at_ns = 0;
};
using EventRing = core::SpscRing<AdapterEventLine, 256>;

// The "event ..." line (without the newline).
std::string format_event(const AdapterEventLine& e);

// A non-real-time thread that prints the ring's events to `out` (flushed per line) until
// stopped; stop() (and the destructor) prints what is still queued and joins.
class EventPrinter {
 public:
  EventPrinter(EventRing& ring, std::FILE* out);
  ~EventPrinter();
  EventPrinter(const EventPrinter&) = delete;
  EventPrinter& operator=(const EventPrinter&) = delete;
  void stop() noexcept;
  [[nodiscard]] uint64_t printed() const noexcept { return printed_.load(); }

 private:
  void drain();
  EventRing& ring_;
  std::FILE* out_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> printed_{0};
  std::thread thread_;
};

struct FollowerSideOptions {
  double record_rate_hz = 500.0;  // follower_state recording rate, Hz
  double state_rate_hz = 0.0;     // FollowerState output (poll_state), Hz; 0: none
  bool events = false;            // push adapter transitions into events()
};

struct FollowerArmFigures {
  uint64_t received = 0, malformed = 0, ring_overflow = 0, engagements = 0;
  uint64_t rejected = 0;             // samples of writers other than the bound one (never applied)
  uint64_t second_source_holds = 0;  // times a second source made the hand hold
  double max_step_mm = 0.0;          // largest target change per tick outside holds, mm
};

struct OutgoingState {
  int hand = 0;
  link::FollowerState state;
};
using OutgoingRing = core::SpscRing<OutgoingState, 256>;

class FollowerSide {
 public:
  // `config`: adapter, rcm and instrument settings; the arms' geometry is derived from the world
  // (sim::follower_config_for) and validated (throws core::ConfigError-like errors with context).
  FollowerSide(const sim::FollowerWorldConfig& world_config, const follower::FollowerConfig& config,
               const FollowerSideOptions& options);
  // An external endpoint (issue 21: e.g. follower::Ros2JointRobot per arm, not owned; they must
  // outlive the side): the arms drive `robots` instead of the built-in simulated FR3s. The world
  // is still built from world_config, only for the arms' geometry (the external robot runs the
  // same scene), and is never stepped; follower_state's rcm_deviation_m and
  // follower/measured_js then come from the joints the robot reports (forward kinematics).
  FollowerSide(const sim::FollowerWorldConfig& world_config, const follower::FollowerConfig& config,
               const FollowerSideOptions& options, follower::EndpointKind endpoint,
               std::array<follower::FollowerRobot*, 2> robots);
  ~FollowerSide();
  FollowerSide(const FollowerSide&) = delete;
  FollowerSide& operator=(const FollowerSide&) = delete;

  // Records this side (channels.hpp) on `lane` of `recorder` (not owned; it must outlive the
  // recording cycles); record_master also writes master_state, for a process where no console
  // writes it. Call before start().
  void record_to(SessionRecorder* recorder, int lane, bool record_master) noexcept {
    recorder_ = recorder;
    record_lane_ = lane;
    record_master_ = record_master;
  }

  // One master-state source per hand (offer() with a SampleSource): the presence window of a
  // second writer and the silence after which a restarted console of the same identity is
  // re-bound. Call before start().
  void set_source_gate(const link::SourceGateConfig& config) noexcept {
    for (auto& g : gates_) g = link::SourceGate(config);
  }

  // Starts both arms at now (adapters enabled). False: a robot gives no feedback.
  [[nodiscard]] bool start(int64_t now_ns);
  // Safe stop: both adapters disabled (the follower holds). Idempotent.
  void stop() noexcept;

  // In-process: wire bytes delivered at now (decode errors count as the adapter's).
  void on_master_state(int hand, std::span<const uint8_t> wire, int64_t publish_ns,
                       int64_t now_ns) noexcept;
  // Transport thread (one per hand): a decoded sample, or a malformed one, for the next step().
  // `source`: the writer it came from. With a writer (!= 0) the hand takes samples from ONE
  // writer, bound when its adapter is enabled (link::SourceGate): samples of any other writer are
  // rejected (counted, never applied or recorded) and, while such a writer is present, the hand
  // holds with kSecondSource. The bound writer changes only through disable → enable (or when it
  // fell silent and a writer of the same identity, a restarted console, takes over). Without a
  // writer (0) every sample is applied (one source by construction).
  void offer(int hand, const link::MasterState& state, int64_t receive_ns, int64_t published_ns,
             const link::SampleSource& source = {}) noexcept;
  void offer_malformed(int hand, int64_t receive_ns,
                       const link::SampleSource& source = {}) noexcept;
  // Page commands addressed to the arms (engage/disable/estop/scale; see page_control.hpp).
  void apply_page_command(const live::LiveCommand& cmd, int64_t now_ns) noexcept;

  // One cycle at now (the slot's time). woke_ns: when the loop actually woke (wall clock; < 0:
  // on time). A cycle more than one period after the previous one advances the platform by
  // every skipped period, so the plant stays on the loop's time.
  void step(int64_t now_ns, int64_t woke_ns = -1) noexcept;

  [[nodiscard]] EventRing& events() noexcept { return events_; }
  [[nodiscard]] bool poll_state(OutgoingState& out) noexcept { return outgoing_.try_pop(out); }

  [[nodiscard]] follower::FollowerArm& arm(int h) { return *arms_[idx(h)]; }
  [[nodiscard]] const follower::FollowerArm& arm(int h) const { return *arms_[idx(h)]; }
  [[nodiscard]] sim::FollowerWorld& world() { return *world_; }
  [[nodiscard]] follower::EndpointKind endpoint() const noexcept { return endpoint_; }
  // Holds of each hand by endpoint fault (an external endpoint's kFollowerFault entries).
  [[nodiscard]] uint64_t endpoint_holds(int h, follower::EndpointFault f) const {
    return endpoint_holds_[idx(h)][static_cast<std::size_t>(f)];
  }
  [[nodiscard]] const follower::FollowerConfig& config() const noexcept { return config_; }
  [[nodiscard]] FollowerArmFigures figures(int h) const {
    FollowerArmFigures f = fig_[idx(h)];
    f.ring_overflow = ring_overflow_[idx(h)].load(std::memory_order_relaxed);
    return f;
  }
  // The hand's source binding and per-writer counts (read it from the loop's thread, or after
  // the loop has stopped).
  [[nodiscard]] const link::SourceGate& source_gate(int h) const { return gates_[idx(h)]; }
  [[nodiscard]] const LiveHandStats& page_stats(int h) const { return page_[idx(h)]; }
  [[nodiscard]] LiveHandStats& page_stats(int h) { return page_[idx(h)]; }
  [[nodiscard]] int64_t cycles() const noexcept { return cycles_; }
  [[nodiscard]] int64_t robot_failures() const noexcept { return robot_failures_; }
  [[nodiscard]] uint64_t events_dropped() const noexcept { return events_dropped_; }
  // Configured target response (τ + dead time), s.
  [[nodiscard]] double lag_s() const noexcept;

 private:
  struct Incoming {
    link::MasterState state;
    int64_t receive_ns = 0;
    int64_t published_ns = 0;
    link::SampleSource source;
    bool malformed = false;
  };
  using IncomingRing = core::SpscRing<Incoming, 256>;
  static std::size_t idx(int h) { return static_cast<std::size_t>(h); }
  void apply(std::size_t a, const link::MasterState& ms, const SampleTiming& t,
             int64_t woke_ns) noexcept;
  void detect_event(std::size_t a, int64_t now_ns, int64_t slots) noexcept;
  void sync_gate(std::size_t a) noexcept;
  void record_external(std::size_t a, int64_t now_ns) noexcept;
  // Whether the sample passes the hand's source gate (counts the rejected ones).
  [[nodiscard]] bool admit(std::size_t a, const Incoming& in, int64_t now_ns) noexcept;

  FollowerSideOptions options_;
  SessionRecorder* recorder_ = nullptr;
  int record_lane_ = 0;
  bool record_master_ = false;
  std::unique_ptr<sim::FollowerWorld> world_;
  follower::EndpointKind endpoint_ = follower::EndpointKind::kSim;
  bool external_ = false;
  std::array<std::array<uint64_t, 8>, 2> endpoint_holds_{};
  std::array<follower::EndpointFault, 2> last_endpoint_{};
  std::array<record::ros::JointState, 2> external_js_;
  std::unique_ptr<PracticeRecord> practice_record_;  // the practice scene's channels
  follower::FollowerConfig config_;
  std::array<std::unique_ptr<follower::FollowerArm>, 2> arms_;
  std::array<FollowerArmRecord, 2> record_;
  std::array<IncomingRing, 2> incoming_;
  std::array<std::atomic<uint64_t>, 2> ring_overflow_{};
  OutgoingRing outgoing_;
  EventRing events_;
  uint64_t events_dropped_ = 0;
  std::array<FollowerArmFigures, 2> fig_{};
  std::array<LiveHandStats, 2> page_{};
  std::array<link::ToolTarget, 2> before_{};
  std::array<link::AdapterState, 2> last_state_{};
  std::array<link::HoldReason, 2> last_reason_{};
  std::array<link::SourceGate, 2> gates_;
  std::array<uint64_t, 2> last_source_{0, 0};
  std::array<int64_t, 2> last_rx_ns_{0, 0};
  std::array<int64_t, 2> apply_late_ns_{0, 0}, cycle_late_max_ns_{0, 0};
  std::array<uint32_t, 2> fs_seq_{0, 0};
  int64_t t0_ns_ = 0;
  int64_t last_slot_ns_ = -1;
  int64_t cycles_ = 0;
  int64_t robot_failures_ = 0;
  int64_t publish_every_ = 0;  // 0: no FollowerState output
  int64_t record_every_ = 2;   // external endpoint: follower_state every this many cycles
  double step_s_ = 0.001;
  bool started_ = false;
};

}  // namespace openmaster::session
