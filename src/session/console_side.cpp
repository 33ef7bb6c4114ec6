#include "session/console_side.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>

#include "sim/leader_oracle.hpp"

namespace openmaster::session {

std::array<leader::LeaderConfig, 2> leader_configs_for_rig(
    const std::array<leader::LeaderConfig, 2>& given, const sim::LeaderWorld& world,
    ArmCalibration calibration, const sim::SimGraspConfig& grasp, double lever_travel_deg) {
  std::array<leader::LeaderConfig, 2> out = given;
  for (int a = 0; a < 2; ++a) {
    const auto i = static_cast<std::size_t>(a);
    auto& lc = out[i];
    const auto& placement = world.config().arms[i];
    lc.placement.base_xyz_m = placement.base_xyz_m;
    lc.placement.base_rpy_rad = placement.base_rpy_rad;
    lc.model = world.config().chain;  // the controller's model is the rig's nominal model
    if (calibration == ArmCalibration::kOracle) {
      const sim::ArmCalibration cal = sim::oracle_arm_calibration(world, a, placement.q0_rad);
      lc.arm.gravity_scale = cal.gravity_scale;
      lc.arm.bias_torque_nm = cal.bias_torque_nm;
      // Grasp: the rig's AS5600 reads zero_deg at lever open and turns sign·gear per lever degree.
      lc.grasp.sign = grasp.sign;
      lc.grasp.open_deg = grasp.sign * grasp.zero_deg[i];
      lc.grasp.closed_deg = lc.grasp.open_deg + grasp.gear_ratio * lever_travel_deg;
    }
  }
  return out;
}

std::array<leader::ConsoleHandDevices, 2> console_hand_devices(
    const sim::ConsoleDevices& dev, std::array<devices::ClutchPedal*, 2> pedals) {
  std::array<leader::ConsoleHandDevices, 2> out;
  for (std::size_t a = 0; a < 2; ++a) {
    out[a] = leader::ConsoleHandDevices{dev.arm[a],
                                        {dev.wrist[a][0], dev.wrist[a][1]},
                                        dev.grasp[a],
                                        pedals[a] != nullptr ? pedals[a] : dev.pedal[a]};
  }
  return out;
}

ConsoleSide::ConsoleSide(const std::array<leader::LeaderConfig, 2>& configs,
                         const std::string& source_dir,
                         const std::array<leader::ConsoleHandDevices, 2>& devices)
    : devices_(devices) {
  for (std::size_t a = 0; a < 2; ++a) {
    hands_[a] = std::make_unique<leader::ConsoleHand>(configs[a], source_dir, devices[a]);
  }
}

ConsoleSide::~ConsoleSide() { stop(); }

void ConsoleSide::activate() {
  for (std::size_t a = 0; a < 2; ++a) {
    if (active_[a]) continue;
    // A hand whose activation throws part-way may have devices active: mark it first, so the
    // safe stop covers it (ConsoleHand::deactivate() is safe on inactive devices).
    active_[a] = true;
    try {
      hands_[a]->activate();
    } catch (...) {
      stop();
      throw;
    }
  }
}

void ConsoleSide::cycle(int64_t now_ns) noexcept {
  for (auto& h : hands_) (void)h->cycle(now_ns);
}

void ConsoleSide::stop() noexcept {
  for (std::size_t a = 0; a < 2; ++a) {
    if (!active_[a]) continue;
    active_[a] = false;
    hands_[a]->deactivate();
    ++deactivations_[a];
  }
}

std::string ConsoleSide::stop_report() const {
  std::string out;
  for (std::size_t a = 0; a < 2; ++a) {
    const leader::ConsoleHandDevices& d = devices_[a];
    const devices::Device* all[] = {d.arm, d.wrist[0], d.wrist[1], d.grasp, d.pedal};
    out += fmt::format("{}{} deactivated {}x (", a == 0 ? "" : "; ", a == 0 ? "right" : "left",
                       deactivations_[a]);
    for (std::size_t k = 0; k < 5; ++k) {
      out += fmt::format("{}{} {}", k == 0 ? "" : ", ", all[k]->name(),
                         devices::device_state_name(all[k]->state()));
    }
    out += ")";
  }
  return out;
}

void HandFigures::add(const leader::ConsoleHand& hand, const core::Vec3* truth_W_m) noexcept {
  const leader::MasterSample& s = hand.sample();
  ++samples;
  namespace sf = leader::sample_flags;
  valid += (s.flags & sf::kValid) != 0;
  wrist_ok += (s.flags & sf::kWristOk) != 0;
  grasp_ok += (s.flags & sf::kGraspOk) != 0;
  arm_ok += (s.flags & sf::kArmOk) != 0;
  engaged += s.clutch != 0;
  if (have_last) {
    double d2 = 0.0;
    for (std::size_t i = 0; i < 3; ++i) {
      const double d = s.position_W_m[i] - last[i];
      d2 += d * d;
    }
    path_m += std::sqrt(d2);
  }
  last = s.position_W_m;
  have_last = true;
  if (truth_W_m != nullptr) {
    const double err = (hand.X_WT().translation() - *truth_W_m).norm();
    est_err_sq += err * err;
    est_err_max = std::max(est_err_max, err);
  }
  grasp_min = std::min(grasp_min, s.grasp);
  grasp_max = std::max(grasp_max, s.grasp);
  transitions = hand.clutch_status().transitions;
}

link::MasterState ConsoleSide::master_state(int h) const {
  link::MasterState ms;
  leader::to_master_state(sample(h), ms);
  return ms;
}

}  // namespace openmaster::session
