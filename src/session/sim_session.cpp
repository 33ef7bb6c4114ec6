#include "session/sim_session.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <memory>

#include "core/clock.hpp"
#include "core/units.hpp"
#include "link/codec.hpp"
#include "link/fault_stage.hpp"
#include "link/inproc.hpp"
#include "session/channels.hpp"
#include "session/follower_side.hpp"
#include "session/safety_envelope.hpp"
#include "session/session_recorder.hpp"
#include "session/slot_monitor.hpp"
#include "sim/scheduler.hpp"

namespace openmaster::session {

namespace {

// The in-process link: per hand a link::InprocChannel carrying MasterState wire bytes with the
// configured latency, and an optional link::FaultStage on the follower side of the channel (what
// the channel delivers passes through the stage, whose output goes to decode and the adapter),
// seeded from link_fault.seed, the session seed and the hand.
class InprocLink {
 public:
  InprocLink(double latency_s, const link::FaultConfig& faults, uint64_t session_seed)
      : channel_{link::InprocChannel(core::s_to_ns(latency_s)),
                 link::InprocChannel(core::s_to_ns(latency_s))} {
    for (std::size_t a = 0; a < 2 && faults.any(); ++a) {
      link::FaultConfig fc = faults;
      fc.seed = faults.seed * 0x9E3779B97F4A7C15ULL + session_seed * 1000003ULL + a;
      stage_[a] = std::make_unique<link::FaultStage>(fc);
    }
  }
  void publish(std::size_t a, const link::MasterState& ms, int64_t now) noexcept {
    link::encode(ms, wire_[a]);
    (void)channel_[a].publish(wire_[a], now);
  }
  template <class F>
  void deliver(std::size_t a, int64_t now, F&& to_side) {
    if (!stage_[a]) {
      channel_[a].deliver(now, to_side);
      return;
    }
    channel_[a].deliver(now, [&](std::span<const uint8_t> bytes, int64_t publish_ns) {
      (void)stage_[a]->push(bytes, publish_ns);
    });
    stage_[a]->pop(now, to_side);
  }
  void account(SimSessionResult& r) const {
    for (std::size_t a = 0; a < 2; ++a) {
      r.link_published += channel_[a].stats().published;
      r.link_delivered += channel_[a].stats().delivered;
      if (stage_[a]) {
        r.link_faults += stage_[a]->stats();
        r.link_fault_in_flight += stage_[a]->pending();
      }
    }
  }

 private:
  std::array<link::InprocChannel, 2> channel_;
  std::array<std::unique_ptr<link::FaultStage>, 2> stage_;
  std::array<std::array<uint8_t, link::kMasterStateWireSize>, 2> wire_{};
};

// The practice scenario's scripted operator wired into the session: each console tick it reads
// what the operator sees (whether each adapter follows, the console's own wrist angles) and sets
// both hands' input on the operator model. No allocation.
class PracticeDriver {
 public:
  PracticeDriver(const SimSessionConfig& cfg, FollowerSide& follower)
      : op_(follower.world(), follower.config(), with_lever(cfg)) {}
  void apply(int64_t since_start_ns, FollowerSide& follower, ConsoleSide& console,
             OperatorTimeline& timeline) noexcept {
    std::array<bool, 2> engaged{};
    std::array<std::array<double, 2>, 2> wrist{};
    for (std::size_t a = 0; a < 2; ++a) {
      const int h = static_cast<int>(a);
      engaged[a] = follower.arm(h).adapter().state() == link::AdapterState::kEngaged;
      wrist[a] = console.master_state(h).wrist_rad;
    }
    op_.update(core::ns_to_s(since_start_ns), core::ns_to_s(kConsolePeriodNs), engaged, wrist, in_);
    for (std::size_t a = 0; a < 2; ++a)
      timeline.current().set_hands_on(static_cast<int>(a), in_[a]);
  }
  [[nodiscard]] const PracticeOperator& op() const noexcept { return op_; }

 private:
  static PracticeOperatorConfig with_lever(const SimSessionConfig& cfg) {
    PracticeOperatorConfig pc = cfg.practice_operator;
    pc.lever_closed_deg = cfg.operator_model.lever_travel_deg;  // the operator's own lever travel
    return pc;
  }
  PracticeOperator op_;
  std::array<sim::HandsOnInput, 2> in_{};
};

// Each loop's slot figures (console 200 Hz, follower 1 kHz) into the result.
void add_loop_figures(const std::array<SlotMonitor, 2>& slots, SimSessionResult& r) {
  for (std::size_t k = 0; k < 2; ++k) {
    const SlotFigures& f = slots[k].figures();
    r.missed_by_loop[k] = f.missed;
    r.overruns_by_loop[k] = f.overruns;
    r.max_late_ms_by_loop[k] = static_cast<double>(f.max_late_ns) * 1e-6;
    r.lateness_by_loop[k] = slots[k].lateness();
    r.missed_deadlines += f.missed;
  }
}

// Per hand: the adapter's alignment, its scale at the end and the page's commands.
void add_adapter_figures(FollowerSide& follower, SimSessionResult& r) {
  for (std::size_t a = 0; a < 2; ++a) {
    r.alignment_F_W[a] = (a == 0 ? follower.config().right : follower.config().left).alignment_F_W;
    r.scale[a] = follower.arm(static_cast<int>(a)).adapter().scale();
    r.live[a] = follower.page_stats(static_cast<int>(a));
  }
}

// The recording's session metadata (record/session_layout.hpp kSessionMetadata).
record::StringMap session_metadata(const SimSessionOptions& o, const SimSessionConfig& cfg,
                                   const FollowerSide& follower) {
  const follower::RcmConfig& rcm = follower.config().rcm;
  return {{"scenario", scenario_name(o.scenario)},
          {"seed", std::to_string(o.seed)},
          {"follower_tau_s", fmt::format("{}", rcm.effective_tau_s())},
          {"follower_dead_time_s", fmt::format("{}", rcm.effective_dead_time_s())},
          {"follower_lag_s", fmt::format("{}", follower.lag_s())},
          {"link_latency_s", fmt::format("{}", cfg.link_latency_s)},
          {"devices", "sim"},
          {"transport", "inproc"},
          {"link_fault", link::to_fault_spec(cfg.link_fault)},
          {"unsafe_overrides", overrides_metadata(o.unsafe_overrides)}};
}

}  // namespace

SimSessionResult run_sim_session(const SimSessionOptions& o) {
  SimSessionConfig cfg = o.config;
  cfg.console.world.truth.seed = o.seed;
  const bool realtime = o.realtime || o.live != nullptr;
  if (realtime) cfg.console.scheduler.pacing = sim::Pacing::kWallClock;
  apply_follower_tau(cfg.follower, o.follower_tau_s);
  // The practice scenario plays in the practice scene.
  if (o.scenario == Scenario::kPractice) cfg.follower_world.practice.enabled = true;
  cfg.link_fault.validate();

  // Console side: simulated rig + devices, real controllers.
  core::SimClock clock;
  sim::SimConsole console(cfg.console, clock, o.source_dir);
  sim::LockstepScheduler scheduler(clock, cfg.console.scheduler);
  ConsoleSide console_side(
      leader_configs_for_rig({cfg.right, cfg.left}, console.world(), cfg.calibration,
                             cfg.console.grasp, cfg.operator_model.lever_travel_deg),
      o.source_dir, console_hand_devices(console.devices()));
  // Follower side: simulated dual-FR3 platform, adapters + RCM controllers.
  FollowerSide follower_side(cfg.follower_world, cfg.follower,
                             {.record_rate_hz = cfg.follower_record_rate_hz});

  InprocLink link(cfg.link_latency_s, cfg.link_fault, o.seed);

  // Recording: the console on lane 0, the follower on lane 1.
  std::filesystem::create_directories(o.out_dir);
  SessionRecorder rec(o.out_dir / "session.mcap", o.source_dir,
                      session_metadata(o, cfg, follower_side),
                      /*lossless=*/!realtime,
                      /*practice=*/cfg.follower_world.practice.enabled);
  follower_side.record_to(&rec, 1, /*record_master=*/false);
  if (o.live != nullptr) {
    rec.attach_live(o.live->server());
    o.live->start();  // before the wall-clock reference of the slot monitors is taken
  }

  OperatorTimeline timeline(
      console.world(), plan_operator_segments(o.scenario, o.duration_s, o.seed, cfg.operator_model,
                                              cfg.bench_segment_s));
  timeline.attach(scheduler);  // first: it sets each tick's rig inputs
  console.attach(scheduler);
  console.activate_all();
  console_side.activate();
  timeline.start(clock.now_ns());
  (void)follower_side.start(clock.now_ns());

  const int64_t sim_start = clock.now_ns();
  core::SteadyClock wall;
  const int64_t wall_start = wall.now_ns();
  const double rtf = cfg.console.scheduler.real_time_factor;
  std::array<SlotMonitor, 2> slots{
      SlotMonitor(kConsolePeriodNs, realtime ? &wall : nullptr, rtf, sim_start),
      SlotMonitor(kFollowerPeriodNs, realtime ? &wall : nullptr, rtf, sim_start)};
  std::array<ConsoleHandRecord, 2> hand_rec{ConsoleHandRecord(0), ConsoleHandRecord(1)};
  HandsOnLimits limits;
  limits.lever_travel_deg = cfg.operator_model.lever_travel_deg;
  std::array<HandsOnDriver, 2> hands_on{HandsOnDriver(limits), HandsOnDriver(limits)};
  // The practice scenario, headless: the scripted operator watching the scene (with --ui a person
  // does the tasks through the page instead).
  std::unique_ptr<PracticeDriver> practice;
  if (o.scenario == Scenario::kPractice && o.live == nullptr) {
    practice = std::make_unique<PracticeDriver>(cfg, follower_side);
  }

  // Live page commands (--ui), at the console rate: the adapters' commands, and the pedal and
  // handle of the simulated operator.
  auto apply_live = [&](int64_t now) {
    live::LiveCommand cmd;
    while (o.live->poll(cmd)) {
      follower_side.apply_page_command(cmd, now);
      for (std::size_t a = 0; a < 2; ++a) {
        if (!live::for_hand(cmd.side, a)) continue;
        const int h = static_cast<int>(a);
        hands_on[a].apply(cmd, follower_side.arm(h).adapter(), now, follower_side.page_stats(h));
      }
    }
    for (std::size_t a = 0; a < 2; ++a) {
      timeline.current().set_hands_on(static_cast<int>(a),
                                      hands_on[a].advance(now, core::ns_to_s(kConsolePeriodNs)));
    }
  };
  scheduler.add_node("console", kConsolePeriodNs, [&](int64_t now) {
    slots[0].cycle(now);
    if (o.live != nullptr) apply_live(now);
    if (practice) practice->apply(now - sim_start, follower_side, console_side, timeline);
    console_side.cycle(now);
    for (std::size_t a = 0; a < 2; ++a) {
      const int h = static_cast<int>(a);
      const link::MasterState ms = console_side.master_state(h);
      link.publish(a, ms, now);
      // The publication time is the MCAP publish_time of master_state; the follower side writes
      // the timing record (one writer per channel keeps the recording deterministic).
      hand_rec[a].record(rec, rec.lane(0), console_side.hand(h), ms, now);
      hand_rec[a].record_truth(rec, rec.lane(0), timeline.current().truth(h), timeline.label(),
                               ms.seq, now);
    }
  });
  scheduler.add_node("follower", kFollowerPeriodNs, [&](int64_t now) {
    slots[1].cycle(now);
    for (std::size_t a = 0; a < 2; ++a) {
      link.deliver(a, now, [&](std::span<const uint8_t> bytes, int64_t publish_ns) {
        follower_side.on_master_state(static_cast<int>(a), bytes, publish_ns, now);
      });
    }
    follower_side.step(now);
  });

  // Run, in pieces (so a stop request or the page is served promptly).
  const bool tty = o.progress && isatty(STDERR_FILENO) != 0;
  const int64_t total_ns = timeline.total_ns();
  const int64_t chunk_ns = o.live != nullptr ? 100'000'000 : 5 * core::kNsPerS;
  for (int64_t done = 0; done < total_ns; done += chunk_ns) {
    if (o.stop != nullptr && o.stop->load()) break;
    scheduler.run_for(std::min(chunk_ns, total_ns - done));
    if (tty) {
      fmt::print(stderr, "\r  simulated {:6.1f} / {:.1f} s  ({})   ",
                 core::ns_to_s(done + chunk_ns), core::ns_to_s(total_ns), timeline.label());
    }
  }
  if (tty) fmt::print(stderr, "\n");
  console_side.stop();
  follower_side.stop();

  SimSessionResult r;
  r.wall_s = static_cast<double>(wall.now_ns() - wall_start) * 1e-9;
  const record::RecorderStats stats = rec.stop();
  r.recording = rec.path();
  r.simulated_s = core::ns_to_s(clock.now_ns() - sim_start);
  r.realtime_factor = r.wall_s > 0 ? r.simulated_s / r.wall_s : 0.0;
  add_loop_figures(slots, r);
  r.recorded = stats.written;
  r.record_dropped = stats.dropped();
  add_adapter_figures(follower_side, r);
  link.account(r);
  r.follower_lag_s = follower_side.lag_s();
  if (practice) {
    r.practice_ran = true;
    r.practice = {practice->op().truth(0), practice->op().truth(1)};
  }
  return r;
}

}  // namespace openmaster::session
