#include "session/console_session.hpp"

#include <algorithm>
#include <stdexcept>

#include "core/clock.hpp"
#include "core/units.hpp"

namespace openmaster::session {

namespace {

sim::SimConsoleConfig paced(sim::SimConsoleConfig c, bool realtime) {
  if (realtime) c.scheduler.pacing = sim::Pacing::kWallClock;
  return c;
}

}  // namespace

ConsoleSession::ConsoleSession(const ConsoleSessionOptions& o, const ConsoleSessionConfig& cfg,
                               const std::string& source_dir)
    : options_(o),
      rig_(o.devices, paced(cfg.console, o.realtime), cfg.devices, cfg.piper_firmware, source_dir),
      timeline_(rig_.world(), plan_operator_segments(o.scenario, o.duration_s, o.seed,
                                                     cfg.operator_model, o.duration_s / 4.0)) {
  timeline_.attach(rig_.scheduler());  // first: it sets each tick's rig inputs
  rig_.attach();
  const sim::ConsoleDevices dev = rig_.devices();
  for (std::size_t a = 0; a < 2 && o.page_pedals; ++a) {
    page_pedal_[a] = std::make_unique<PagePedal>(*dev.pedal[a]);
    page_[a].emplace(*page_pedal_[a]);
  }
  side_ = std::make_unique<ConsoleSide>(
      leader_configs_for_rig({cfg.right, cfg.left}, rig_.world(), cfg.calibration,
                             cfg.console.grasp, cfg.operator_model.lever_travel_deg),
      source_dir, console_hand_devices(dev, {page_pedal_[0].get(), page_pedal_[1].get()}));
  rig_.scheduler().add_node("console", kConsolePeriodNs, [this](int64_t now) { cycle(now); });
}

void ConsoleSession::attach_page(live::LiveUi* live) {
  if (live != nullptr && !options_.page_pedals) {
    throw std::logic_error("console session: a page needs page_pedals");
  }
  live_ = live;
}

void ConsoleSession::cycle(int64_t now) noexcept {
  if (last_cycle_ns_ >= 0 && now - last_cycle_ns_ != kConsolePeriodNs) ++missed_;
  last_cycle_ns_ = now;
  live::LiveCommand cmd;
  while (live_ != nullptr && live_->poll(cmd)) {  // before the hands read their pedals
    for (std::size_t a = 0; a < 2; ++a) {
      if (live::for_hand(cmd.side, a)) (void)page_[a]->apply(cmd.kind, now);
    }
  }
  side_->cycle(now);
  for (std::size_t a = 0; a < 2; ++a) {
    const int h = static_cast<int>(a);
    const link::MasterState ms = side_->master_state(h);
    if (sink_ != nullptr) sink_->publish(h, ms);
    const core::Vec3 truth = rig_.world().X_WT(h).translation();
    fig_[a].add(side_->hand(h), &truth);
    if (recorder_ != nullptr) {
      record_[a].record(*recorder_, recorder_->lane(0), side_->hand(h), ms, now);
      record_[a].record_truth(*recorder_, recorder_->lane(0), timeline_.current().truth(h),
                              timeline_.label(), ms.seq, now);
    }
  }
  rig_.account_cycle();
}

void ConsoleSession::run(const std::atomic<bool>& stop) {
  core::SimClock& clock = rig_.clock();
  timeline_.start(clock.now_ns());
  const int64_t t0 = clock.now_ns();
  core::SteadyClock wall;
  const int64_t wall0 = wall.now_ns();
  const int64_t total = core::s_to_ns(options_.duration_s);
  constexpr int64_t kPieceNs = 100'000'000;
  for (int64_t done = 0; done < total && !stop.load(); done += kPieceNs) {
    rig_.scheduler().run_for(std::min(kPieceNs, total - done));
  }
  wall_s_ = static_cast<double>(wall.now_ns() - wall0) * 1e-9;
  simulated_s_ = core::ns_to_s(clock.now_ns() - t0);
}

}  // namespace openmaster::session
