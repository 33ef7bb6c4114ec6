#include "session/page_control.hpp"

#include <algorithm>

namespace openmaster::session {

using live::LiveCommandKind;

void PagePedal::activate() {
  device_.activate();
  device_level_ = device_.pressed();
}

bool PagePedal::poll(devices::PedalEvent& out) noexcept {
  devices::PedalEvent e;
  while (device_.poll(e)) {
    device_level_ = e.pressed;
    if (mode_ == Mode::kDevice && e.pressed != level_) {
      level_ = e.pressed;
      out = e;
      return true;
    }
  }
  const bool want = mode_ == Mode::kHeld ? true : mode_ == Mode::kUp ? false : device_level_;
  if (want == level_) return false;
  level_ = want;
  out = devices::PedalEvent{mode_ns_, want};
  return true;
}

bool PageClutch::apply(LiveCommandKind kind, int64_t now_ns) noexcept {
  switch (kind) {
    case LiveCommandKind::kEngage:
      if (estopped_) {
        ++stats_.refused_estopped;
        return false;
      }
      ++stats_.engage;
      pedal_.set_mode(PagePedal::Mode::kHeld, now_ns);
      return true;
    case LiveCommandKind::kRelease:
      ++stats_.release;
      if (!estopped_ && pedal_.mode() == PagePedal::Mode::kHeld) {
        pedal_.set_mode(PagePedal::Mode::kDevice, now_ns);
      }
      return true;
    case LiveCommandKind::kDisable:
      ++stats_.disable;
      estopped_ = false;
      pedal_.set_mode(PagePedal::Mode::kUp, now_ns);
      return true;
    case LiveCommandKind::kEstop:
      ++stats_.estop;
      estopped_ = true;
      pedal_.set_mode(PagePedal::Mode::kUp, now_ns);
      return true;
    case LiveCommandKind::kScale:
    case LiveCommandKind::kHand:
      return false;
  }
  return false;
}

const char* PageClutch::describe() const noexcept {
  if (estopped_) return "e-stopped";
  switch (pedal_.mode()) {
    case PagePedal::Mode::kHeld:
      return "held by the page";
    case PagePedal::Mode::kUp:
      return "disabled by the page";
    case PagePedal::Mode::kDevice:
      break;
  }
  return "the console's";
}

void apply_adapter_command(const live::LiveCommand& cmd, follower::EndpointAdapter& adapter,
                           int64_t now_ns, LiveHandStats& stats) noexcept {
  switch (cmd.kind) {
    case LiveCommandKind::kEngage:
      ++stats.engage;
      if (adapter.state() == link::AdapterState::kDisabled) adapter.enable(now_ns);
      break;
    case LiveCommandKind::kDisable:
      ++stats.disable;
      adapter.disable();
      break;
    case LiveCommandKind::kEstop:
      ++stats.estop;
      adapter.estop();
      break;
    case LiveCommandKind::kScale:
      ++stats.scale;
      if (!adapter.set_scale(cmd.value)) ++stats.scale_refused;
      break;
    case LiveCommandKind::kRelease:
    case LiveCommandKind::kHand:
      break;
  }
}

void HandsOnDriver::apply(const live::LiveCommand& cmd, follower::EndpointAdapter& adapter,
                          int64_t now_ns, LiveHandStats& stats) noexcept {
  switch (cmd.kind) {
    case LiveCommandKind::kEngage:
      input_.pedal = 1;
      break;
    case LiveCommandKind::kRelease:
      ++stats.release;
      input_.pedal = 0;
      break;
    case LiveCommandKind::kDisable:
      input_.pedal = 0;
      break;
    case LiveCommandKind::kEstop:
    case LiveCommandKind::kScale:
      break;
    case LiveCommandKind::kHand: {
      ++stats.hand;
      commanded_W_m_ += core::Vec3(cmd.dx_m, cmd.dy_m, cmd.dz_m);
      const double n = commanded_W_m_.norm();
      if (n > limits_.reach_m) commanded_W_m_ *= limits_.reach_m / n;
      twist_ = cmd.twist;
      yaw_ = cmd.yaw;
      input_.lever_deg = cmd.grasp * limits_.lever_travel_deg;
      input_.pedal = cmd.clutch ? 1 : 0;
      if (cmd.clutch && adapter.state() == link::AdapterState::kDisabled) adapter.enable(now_ns);
      last_hand_ns_ = now_ns;
      break;
    }
  }
}

const sim::HandsOnInput& HandsOnDriver::advance(int64_t now_ns, double dt_s) noexcept {
  const core::Vec3 d = commanded_W_m_ - input_.offset_W_m;
  const double step = limits_.speed_m_s * dt_s;
  input_.offset_W_m += d.norm() > step ? core::Vec3(d * (step / d.norm())) : d;
  if (last_hand_ns_ >= 0 && now_ns - last_hand_ns_ > limits_.hand_timeout_ns) {
    twist_ = 0.0;
    yaw_ = 0.0;
  }
  input_.roll_rad = std::clamp(input_.roll_rad + twist_ * limits_.twist_rate_rad_s * dt_s,
                               -limits_.twist_max_rad, limits_.twist_max_rad);
  input_.yaw_rad = std::clamp(input_.yaw_rad + yaw_ * limits_.twist_rate_rad_s * dt_s,
                              -limits_.twist_max_rad, limits_.twist_max_rad);
  return input_;
}

}  // namespace openmaster::session
