#pragma once
// ConsoleSide: both hands of the console as one object — the leader configs derived once, two
// leader::ConsoleHand over the given devices, the 200 Hz cycle, and the safe stop.
//
//   session::ConsoleSide side(configs, source_dir, devices);   // configures nothing yet
//   side.activate();          // configure + activate every device of both hands (may throw)
//   ... side.cycle(now) at 200 Hz ...
//   // leaving scope — normal end, exception, a signal that ends the loop — deactivates every
//   // activated hand exactly once (zero current and torque, then every device deactivated).
//
// activate() is all or nothing: when a device of the second hand refuses, the first hand is
// deactivated before the error propagates. stop() is idempotent and never throws.

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "leader/config.hpp"
#include "leader/console_hand.hpp"
#include "link/messages.hpp"
#include "sim/leader_world.hpp"
#include "sim/sim_devices.hpp"

namespace openmaster::session {

inline constexpr int64_t kConsolePeriodNs = 5'000'000;  // 200 Hz

// Where the arms' Eq. 1 parameters (S_g, τ_b) and the grasp calibration come from: this
// simulated unit's truth (oracle), or the given leader configs (calibrated files).
enum class ArmCalibration { kOracle, kConfig };

// The leader configs of a simulated (or emulated) rig: placement and the controller's model from
// the rig, Eq. 1 parameters and the grasp calibration by `calibration`.
std::array<leader::LeaderConfig, 2> leader_configs_for_rig(
    const std::array<leader::LeaderConfig, 2>& given, const sim::LeaderWorld& world,
    ArmCalibration calibration, const sim::SimGraspConfig& grasp, double lever_travel_deg);

// The hands' device pointers of a simulated or emulated console; `pedals` (when not null)
// replaces each hand's pedal (e.g. by a PagePedal around it).
std::array<leader::ConsoleHandDevices, 2> console_hand_devices(
    const sim::ConsoleDevices& devices, std::array<devices::ClutchPedal*, 2> pedals = {});

// A console hand's figures over a session (printed by `console`): sample flags, engagement,
// tool path, and — on a simulated rig — the estimate's error against the rig's true tool point.
struct HandFigures {
  int64_t samples = 0;
  int64_t valid = 0, wrist_ok = 0, grasp_ok = 0, arm_ok = 0, engaged = 0;
  double path_m = 0.0;
  double est_err_sq = 0.0;  // Σ |p_est − p_true|², m² (simulated rig only)
  double est_err_max = 0.0;
  double grasp_min = 1e9, grasp_max = -1e9;
  uint32_t transitions = 0;
  std::array<double, 3> last{};
  bool have_last = false;
  // One cycle's sample; truth_W_m: the rig's true tool point (nullptr: no truth).
  void add(const leader::ConsoleHand& hand, const core::Vec3* truth_W_m) noexcept;
};

class ConsoleSide {
 public:
  ConsoleSide(const std::array<leader::LeaderConfig, 2>& configs, const std::string& source_dir,
              const std::array<leader::ConsoleHandDevices, 2>& devices);
  ~ConsoleSide();
  ConsoleSide(const ConsoleSide&) = delete;
  ConsoleSide& operator=(const ConsoleSide&) = delete;

  void activate();
  // One 200 Hz cycle of both hands (right, then left); the samples are sample(0), sample(1).
  void cycle(int64_t now_ns) noexcept;
  // Safe stop: each activated hand is deactivated once. Never throws.
  void stop() noexcept;

  [[nodiscard]] bool active() const noexcept { return active_[0] || active_[1]; }
  [[nodiscard]] leader::ConsoleHand& hand(int h) { return *hands_[idx(h)]; }
  [[nodiscard]] const leader::ConsoleHand& hand(int h) const { return *hands_[idx(h)]; }
  [[nodiscard]] const leader::MasterSample& sample(int h) const { return hands_[idx(h)]->sample(); }
  // The sample as it crosses the link.
  [[nodiscard]] link::MasterState master_state(int h) const;
  // How often each hand has been deactivated (for the safe-stop checks): 0 or 1.
  [[nodiscard]] int deactivations(int h) const noexcept { return deactivations_[idx(h)]; }
  // One line for the log after a stop: per hand, how often it was deactivated and each device's
  // state, e.g. "right deactivated 1x (piper_right inactive, wrist_q7 inactive, ...)".
  [[nodiscard]] std::string stop_report() const;

 private:
  static std::size_t idx(int h) { return static_cast<std::size_t>(h); }
  std::array<std::unique_ptr<leader::ConsoleHand>, 2> hands_;
  std::array<leader::ConsoleHandDevices, 2> devices_{};
  std::array<bool, 2> active_{false, false};
  std::array<int, 2> deactivations_{0, 0};
};

}  // namespace openmaster::session
