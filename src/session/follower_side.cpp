#include "session/follower_side.hpp"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "core/units.hpp"
#include "link/codec.hpp"
#include "sim/follower_platform.hpp"

namespace openmaster::session {

void apply_follower_tau(follower::FollowerConfig& config, double tau_s) {
  if (tau_s == 0.0) {
    config.rcm.response = follower::Response::kFast;
  } else if (tau_s > 0.0) {
    config.rcm.response = follower::Response::kLag;
    config.rcm.tau_s = tau_s;
  }
}

std::string format_event(const AdapterEventLine& e) {
  std::string reason = link::hold_reason_name(e.reason);
  for (char& c : reason) {
    if (c == ' ') c = '_';
  }
  std::string line = fmt::format(
      "event t_s={:.4f} hand={} state={} reason={} since_rx_ms={:.2f} since_valid_ms={:.2f} "
      "tick_gap_ms={:.2f} late_ms={:.2f} jump_mm={:.4f} resyncs={} source={:x} rejected={}",
      core::ns_to_s(e.t_ns), e.hand == 0 ? "right" : "left", link::adapter_state_name(e.state),
      reason, e.since_rx_ms, e.since_valid_ms, e.tick_gap_ms, e.late_ms, e.jump_mm, e.resyncs,
      e.source, e.rejected);
  if (e.external) {
    line += fmt::format(" endpoint={} cause_ms={:.2f} at_ns={}",
                        follower::endpoint_fault_name(e.endpoint), e.cause_ms, e.at_ns);
  }
  return line;
}

EventPrinter::EventPrinter(EventRing& ring, std::FILE* out) : ring_(ring), out_(out) {
  thread_ = std::thread([this] {
    while (!stop_.load(std::memory_order_acquire)) {
      drain();
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    drain();
  });
}

EventPrinter::~EventPrinter() { stop(); }

void EventPrinter::stop() noexcept {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void EventPrinter::drain() {
  AdapterEventLine e;
  while (ring_.try_pop(e)) {
    std::fputs(format_event(e).c_str(), out_);
    std::fputc('\n', out_);
    std::fflush(out_);
    printed_.fetch_add(1, std::memory_order_relaxed);
  }
}

FollowerSide::FollowerSide(const sim::FollowerWorldConfig& world_config,
                           const follower::FollowerConfig& config,
                           const FollowerSideOptions& options)
    : options_(options),
      world_(std::make_unique<sim::FollowerWorld>(world_config)),
      config_(sim::follower_config_for(config, *world_)),
      record_{FollowerArmRecord(0, options.record_rate_hz),
              FollowerArmRecord(1, options.record_rate_hz)} {
  follower::validate(config_, "follower config (derived from the simulated platform)");
  arms_[0] = std::make_unique<follower::FollowerArm>(link::Side::kRight, config_, world_->robot(0));
  arms_[1] = std::make_unique<follower::FollowerArm>(link::Side::kLeft, config_, world_->robot(1));
  for (std::size_t a = 0; a < 2; ++a) {
    last_state_[a] = arms_[a]->adapter().state();
    last_reason_[a] = arms_[a]->adapter().reason();
  }
  if (options.state_rate_hz > 0.0) {
    publish_every_ = std::max<int64_t>(1, std::llround(1000.0 / options.state_rate_hz));
  }
  step_s_ = world_->timestep_s() * std::round(1e-3 / world_->timestep_s());
  if (world_->practice()) practice_record_ = std::make_unique<PracticeRecord>(*world_);
}

FollowerSide::FollowerSide(const sim::FollowerWorldConfig& world_config,
                           const follower::FollowerConfig& config,
                           const FollowerSideOptions& options, follower::EndpointKind endpoint,
                           std::array<follower::FollowerRobot*, 2> robots)
    : options_(options),
      world_(std::make_unique<sim::FollowerWorld>(world_config)),
      endpoint_(endpoint),
      external_(true),
      config_(sim::follower_config_for(config, *world_)),
      record_{FollowerArmRecord(0, options.record_rate_hz),
              FollowerArmRecord(1, options.record_rate_hz)} {
  follower::validate(config_, "follower config (derived from the simulated platform)");
  for (std::size_t a = 0; a < 2; ++a) {
    if (robots[a] == nullptr) {
      throw std::invalid_argument(fmt::format("FollowerSide: no {} robot for the {} endpoint",
                                              a == 0 ? "right" : "left",
                                              follower::endpoint_kind_name(endpoint)));
    }
    arms_[a] = std::make_unique<follower::FollowerArm>(
        a == 0 ? link::Side::kRight : link::Side::kLeft, config_, *robots[a]);
    last_state_[a] = arms_[a]->adapter().state();
    last_reason_[a] = arms_[a]->adapter().reason();
    record::ros::JointState& js = external_js_[a];
    for (int i = 0; i < 7; ++i) js.name.push_back(fmt::format("fr3_joint{}", i + 1));
    js.position.assign(7, 0.0);
    js.velocity.assign(7, 0.0);
    js.effort.assign(7, 0.0);
    js.header.frame_id = a == 0 ? "right_fr3_base" : "left_fr3_base";
  }
  if (options.state_rate_hz > 0.0) {
    publish_every_ = std::max<int64_t>(1, std::llround(1000.0 / options.state_rate_hz));
  }
  step_s_ = 1e-3;
  record_every_ =
      std::max<int64_t>(1, std::llround(1000.0 / std::max(1.0, options.record_rate_hz)));
}

FollowerSide::~FollowerSide() { stop(); }

bool FollowerSide::start(int64_t now_ns) {
  t0_ns_ = now_ns;
  bool ok = true;
  for (auto& arm : arms_) ok = arm->start(now_ns) && ok;
  started_ = true;
  for (std::size_t a = 0; a < 2; ++a) {
    last_state_[a] = arms_[a]->adapter().state();
    last_reason_[a] = arms_[a]->adapter().reason();
    sync_gate(a);
  }
  return ok;
}

void FollowerSide::stop() noexcept {
  if (!started_) return;
  started_ = false;
  for (auto& arm : arms_) arm->stop();
}

double FollowerSide::lag_s() const noexcept {
  return config_.rcm.effective_tau_s() + config_.rcm.effective_dead_time_s();
}

void FollowerSide::on_master_state(int hand, std::span<const uint8_t> wire, int64_t publish_ns,
                                   int64_t now_ns) noexcept {
  const std::size_t a = idx(hand);
  last_rx_ns_[a] = now_ns;
  link::MasterState ms;
  if (!link::decode(wire, ms).ok()) {
    ++fig_[a].malformed;
    (void)arms_[a]->on_decode_error(now_ns);
    return;
  }
  SampleTiming t;
  t.sampled_ns = ms.stamp_ns;  // in-process: the console's clock is this clock
  t.published_ns = publish_ns;
  t.received_ns = now_ns;
  t.applied_ns = now_ns;
  apply(a, ms, t, now_ns);
}

void FollowerSide::offer(int hand, const link::MasterState& state, int64_t receive_ns,
                         int64_t published_ns, const link::SampleSource& source) noexcept {
  Incoming in;
  in.state = state;
  in.receive_ns = receive_ns;
  in.published_ns = published_ns;
  in.source = source;
  if (!incoming_[idx(hand)].try_push(in)) {
    ring_overflow_[idx(hand)].fetch_add(1, std::memory_order_relaxed);
  }
}

void FollowerSide::offer_malformed(int hand, int64_t receive_ns,
                                   const link::SampleSource& source) noexcept {
  Incoming in;
  in.receive_ns = receive_ns;
  in.source = source;
  in.malformed = true;
  if (!incoming_[idx(hand)].try_push(in)) {
    ring_overflow_[idx(hand)].fetch_add(1, std::memory_order_relaxed);
  }
}

void FollowerSide::apply_page_command(const live::LiveCommand& cmd, int64_t now_ns) noexcept {
  for (std::size_t a = 0; a < 2; ++a) {
    if (live::for_hand(cmd.side, a)) {
      apply_adapter_command(cmd, arms_[a]->adapter(), now_ns, page_[a]);
      // Disable unbinds the hand's source, whatever follows in the same cycle.
      if (cmd.kind == live::LiveCommandKind::kDisable) gates_[a].close();
      sync_gate(a);
    }
  }
}

void FollowerSide::sync_gate(std::size_t a) noexcept {
  const bool enabled = arms_[a]->adapter().state() != link::AdapterState::kDisabled;
  if (enabled && !gates_[a].is_open()) gates_[a].open();
  if (!enabled && gates_[a].is_open()) gates_[a].close();
}

bool FollowerSide::admit(std::size_t a, const Incoming& in, int64_t now_ns) noexcept {
  if (in.source.writer == 0) return true;  // one source by construction
  const link::SourceVerdict v = gates_[a].admit(in.source, now_ns, !in.malformed);
  if (!link::rejected(v)) return true;
  ++fig_[a].rejected;
  return false;
}

void FollowerSide::apply(std::size_t a, const link::MasterState& ms, const SampleTiming& t,
                         int64_t woke_ns) noexcept {
  follower::FollowerArm& arm = *arms_[a];
  ++fig_[a].received;
  const follower::AdapterEvent ev = arm.on_master_state(ms, t.applied_ns);
  if (ev == follower::AdapterEvent::kEngaged) ++fig_[a].engagements;
  if (ev != follower::AdapterEvent::kDropped && arm.adapter().last_valid_rx_ns() == t.applied_ns) {
    apply_late_ns_[a] = std::max<int64_t>(0, woke_ns - t.received_ns - kFollowerPeriodNs);
    cycle_late_max_ns_[a] = 0;
  }
  if (recorder_ != nullptr) {
    record_[a].record_sample(*recorder_, recorder_->lane(record_lane_), arm, ms, t,
                             ev == follower::AdapterEvent::kDropped, record_master_);
  }
}

void FollowerSide::step(int64_t now, int64_t woke_ns) noexcept {
  const bool on_time = woke_ns < 0;
  if (on_time) woke_ns = now;
  const int64_t slots =
      last_slot_ns_ < 0 ? 1 : std::max<int64_t>(1, (now - last_slot_ns_) / kFollowerPeriodNs);
  // This cycle's wake-up against the slot one period after the previous one (a skipped slot
  // counts as a period late).
  const int64_t cycle_late_ns =
      last_slot_ns_ < 0 || on_time
          ? 0
          : std::max<int64_t>(0, woke_ns - last_slot_ns_ - kFollowerPeriodNs);
  for (int64_t& l : cycle_late_max_ns_) l = std::max(l, cycle_late_ns);
  last_slot_ns_ = now;
  for (std::size_t a = 0; a < 2; ++a) {
    follower::FollowerArm& arm = *arms_[a];
    sync_gate(a);
    Incoming in;
    while (incoming_[a].try_pop(in)) {
      if (!admit(a, in, now)) continue;  // another writer's sample: never reaches the adapter
      last_rx_ns_[a] = in.receive_ns;
      if (in.malformed) {
        ++fig_[a].malformed;
        (void)arm.on_decode_error(now);
        continue;
      }
      SampleTiming t;
      t.sampled_ns = in.published_ns;  // the console publishes as it samples
      t.published_ns = in.published_ns;
      t.received_ns = in.receive_ns;
      t.applied_ns = now;
      apply(a, in.state, t, woke_ns);
    }
    const bool second = gates_[a].second_source(now);
    if (second != arm.adapter().second_source()) {
      if (second) ++fig_[a].second_source_holds;
      arm.adapter().set_second_source(second, now);
    }
    if (!arm.step(now)) ++robot_failures_;
    detect_event(a, now, slots);
    if (publish_every_ > 0 && cycles_ % publish_every_ == 0) {
      OutgoingState out;
      out.hand = static_cast<int>(a);
      out.state = arm.state();
      out.state.seq = fs_seq_[a]++;
      // The platform's truth in process; an external robot's from its reported joints (FK).
      if (!external_) out.state.rcm_deviation_m = world_->rcm_deviation_m(static_cast<int>(a));
      (void)outgoing_.try_push(out);
    }
    if (recorder_ != nullptr && !external_) {
      record_[a].record_cycle(*recorder_, recorder_->lane(record_lane_), arm, *world_, cycles_,
                              now);
    }
    if (recorder_ != nullptr && external_) record_external(a, now);
  }
  // The practice scene's channels, when the recording has them (SessionRecorder's practice).
  if (practice_record_ && recorder_ != nullptr && recorder_->channels(0).instrument != 0) {
    practice_record_->record_cycle(*recorder_, recorder_->lane(record_lane_), *world_, cycles_,
                                   now);
  }
  ++cycles_;
  if (!external_) (void)world_->step(step_s_ * static_cast<double>(slots));
}

void FollowerSide::record_external(std::size_t a, int64_t now) noexcept {
  const follower::FollowerArm& arm = *arms_[a];
  const HandChannels& ch = recorder_->channels(static_cast<int>(a));
  record::RecordLane& lane = recorder_->lane(record_lane_);
  if (cycles_ % record_every_ == 0) {
    const link::FollowerState& fs = arm.state();  // rcm_deviation_m: FK of the reported joints
    recorder_->push(lane, ch.follower_state, fs.seq, now, now, fs);
  }
  if (cycles_ % 10 == 0) {
    record::ros::JointState& js = external_js_[a];
    js.header.stamp = record::ros::Time::from_ns(now);
    const auto& fb = arm.feedback();
    for (std::size_t j = 0; j < 7; ++j) {
      js.position[j] = fb.q_rad[static_cast<int>(j)];
      js.velocity[j] = fb.qd_rad_s[static_cast<int>(j)];
    }
    recorder_->push(lane, ch.follower_js, static_cast<uint32_t>(cycles_), now, now, js);
  }
}

void FollowerSide::detect_event(std::size_t a, int64_t now, int64_t slots) noexcept {
  const follower::FollowerArm& arm = *arms_[a];
  const link::ToolTarget& after = arm.adapter().target();
  const link::ToolTarget& before = before_[a];
  double d2 = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    const double d = after.tip_F_m[i] - before.tip_F_m[i];
    d2 += d * d;
  }
  const double step_mm = cycles_ == 0 ? 0.0 : std::sqrt(d2) * 1e3;
  if (cycles_ > 0 && !before.hold && !after.hold) {
    fig_[a].max_step_mm = std::max(fig_[a].max_step_mm, step_mm);
  }
  before_[a] = after;
  const link::AdapterState st = arm.adapter().state();
  const link::HoldReason why = arm.adapter().reason();
  const uint64_t source = gates_[a].bound() ? gates_[a].bound_source().writer : 0;
  const follower::EndpointFault ef =
      external_ ? arm.endpoint_fault() : follower::EndpointFault::kNone;
  if (st == last_state_[a] && why == last_reason_[a] && source == last_source_[a] &&
      ef == last_endpoint_[a]) {
    return;
  }
  if (external_ && ef != last_endpoint_[a] && ef != follower::EndpointFault::kNone &&
      static_cast<std::size_t>(ef) < endpoint_holds_[a].size()) {
    ++endpoint_holds_[a][static_cast<std::size_t>(ef)];
  }
  last_state_[a] = st;
  last_reason_[a] = why;
  last_source_[a] = source;
  last_endpoint_[a] = ef;
  if (!options_.events) return;
  AdapterEventLine e;
  e.t_ns = now - t0_ns_;
  e.hand = static_cast<int>(a);
  e.state = st;
  e.reason = why;
  e.since_rx_ms = last_rx_ns_[a] > 0 ? static_cast<double>(now - last_rx_ns_[a]) * 1e-6 : -1.0;
  e.since_valid_ms = static_cast<double>(now - arm.adapter().last_valid_rx_ns()) * 1e-6;
  e.tick_gap_ms = static_cast<double>(slots * kFollowerPeriodNs) * 1e-6;
  e.late_ms = static_cast<double>(apply_late_ns_[a] + cycle_late_max_ns_[a]) * 1e-6;
  e.jump_mm = step_mm;
  e.resyncs = arm.adapter().resyncs();
  e.source = source;
  e.rejected = gates_[a].rejected_total();
  if (external_) {
    e.external = true;
    e.endpoint = ef;
    const int64_t cause = arms_[a]->robot().fault_cause_ns();
    // The cause's time is when it was seen (a sample's arrival, a read), which can fall after
    // the cycle's slot time by up to the cycle's wake-up delay: 0 then.
    e.cause_ms = ef != follower::EndpointFault::kNone && cause > 0
                     ? std::max(0.0, static_cast<double>(now - cause) * 1e-6)
                     : 0.0;
    e.at_ns = now;
  }
  if (!events_.try_push(e)) ++events_dropped_;
}

}  // namespace openmaster::session
