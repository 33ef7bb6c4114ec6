#pragma once
// The live page's commands as control state, one class per side of the link:
//
// - PagePedal (console): a hand's clutch pedal as the page sees it. The device's own transitions
//   pass through until the page takes the pedal (held, or forced up); a change of who decides is
//   one edge, stamped at the command. PageClutch is its command state machine with the e-stop
//   latch:
//
//     state \ command   engage              release            disable          estop
//     console's pedal   held (engage++)     console's          up (disable++)   up, latched
//     held by the page  held (engage++)     console's          up               up, latched
//     up (disabled)     held (engage++)     up                 up               up, latched
//     e-stopped         e-stopped (refused) e-stopped          up, unlatched    e-stopped
//
//   (release++ and estop++ count every such command.) Scale and hands-on input belong to the
//   follower and to the simulated operator; the console refuses them.
// - apply_adapter_command (follower): engage enables a disabled adapter (engaging itself is the
//   pedal's), disable, estop (the adapter's latch), scale (refused unless released).
// - HandsOnDriver (simulated console): the page's hands-on input moved through the simulated
//   operator — the drag displaces the hand target at a bounded speed, so the handle is moved by
//   forces and the controllers see what they see with a person.
//
// All run on the control thread and never allocate.

#include <array>
#include <cstdint>

#include "core/units.hpp"
#include "devices/clutch_pedal.hpp"
#include "follower/endpoint_adapter.hpp"
#include "live/live_commands.hpp"
#include "sim/operator_model.hpp"

namespace openmaster::session {

class PagePedal final : public devices::ClutchPedal {
 public:
  enum class Mode : uint8_t { kDevice, kHeld, kUp };
  explicit PagePedal(devices::ClutchPedal& device) : device_(device) {}
  const char* name() const noexcept override { return device_.name(); }
  void configure() override { device_.configure(); }
  void activate() override;
  void deactivate() noexcept override { device_.deactivate(); }
  [[nodiscard]] devices::DeviceState state() const noexcept override { return device_.state(); }
  [[nodiscard]] devices::Fault fault() const noexcept override { return device_.fault(); }
  bool clear_fault() noexcept override { return device_.clear_fault(); }
  [[nodiscard]] bool pressed() const noexcept override { return level_; }
  [[nodiscard]] bool poll(devices::PedalEvent& out) noexcept override;
  void set_mode(Mode mode, int64_t now_ns) noexcept {
    mode_ = mode;
    mode_ns_ = now_ns;
  }
  [[nodiscard]] Mode mode() const noexcept { return mode_; }

 private:
  devices::ClutchPedal& device_;
  Mode mode_ = Mode::kDevice;
  int64_t mode_ns_ = 0;
  bool device_level_ = false;  // the device's level, from its own transitions
  bool level_ = false;         // the level reported to the hand
};

// Page commands applied on the console, per hand.
struct PageHandStats {
  uint64_t engage = 0, release = 0, disable = 0, estop = 0;
  uint64_t refused_estopped = 0;  // engage while the e-stop is latched
};

// The console's page control of one hand: the command table above, driving a PagePedal.
class PageClutch {
 public:
  explicit PageClutch(PagePedal& pedal) : pedal_(pedal) {}
  // Applies one command (kinds other than engage/release/disable/estop are ignored: the console
  // refuses them before they reach the ring). Returns false when it was refused (e-stopped).
  bool apply(live::LiveCommandKind kind, int64_t now_ns) noexcept;
  [[nodiscard]] bool estopped() const noexcept { return estopped_; }
  [[nodiscard]] PagePedal::Mode mode() const noexcept { return pedal_.mode(); }
  [[nodiscard]] const PageHandStats& stats() const noexcept { return stats_; }
  // "e-stopped", "held by the page", "disabled by the page", "the console's".
  [[nodiscard]] const char* describe() const noexcept;

 private:
  PagePedal& pedal_;
  PageHandStats stats_;
  bool estopped_ = false;
};

// Page commands applied on one follower arm (and, in `sim`, on the simulated operator), counted.
struct LiveHandStats {
  uint64_t engage = 0, release = 0, disable = 0, estop = 0, scale = 0, scale_refused = 0, hand = 0;
};

// The page commands an endpoint adapter carries out (`sim` and `follower`): engage = enable a
// disabled adapter, disable, estop, scale (refused unless released, counted in scale_refused).
// Other kinds are left to the caller.
void apply_adapter_command(const live::LiveCommand& cmd, follower::EndpointAdapter& adapter,
                           int64_t now_ns, LiveHandStats& stats) noexcept;

// The page's hands-on input for one simulated hand (`sim --scenario hands-on`).
struct HandsOnLimits {
  double speed_m_s = 0.10;                // hand target speed limit
  double reach_m = 0.15;                  // largest displacement from the start pose
  double twist_rate_rad_s = 1.0;          // roll (and yaw) rate at |twist| (|yaw|) = 1
  double twist_max_rad = 1.5;             // largest extra roll (and yaw)
  int64_t hand_timeout_ns = 500'000'000;  // twist stops without messages
  double lever_travel_deg = 19.53;        // lever angle at grasp = 1 (the operator config's)
};

class HandsOnDriver {
 public:
  explicit HandsOnDriver(const HandsOnLimits& limits = {}) : limits_(limits) {}
  // One page command for this hand: engage/release/disable drive the pedal; hand sets the
  // drag, twist, grasp and pedal (and enables a disabled adapter when the pedal is held).
  void apply(const live::LiveCommand& cmd, follower::EndpointAdapter& adapter, int64_t now_ns,
             LiveHandStats& stats) noexcept;
  // Advances the rate-limited input by dt_s and returns it (for OperatorModel::set_hands_on).
  const sim::HandsOnInput& advance(int64_t now_ns, double dt_s) noexcept;
  [[nodiscard]] const sim::HandsOnInput& input() const noexcept { return input_; }
  [[nodiscard]] const core::Vec3& commanded_W_m() const noexcept { return commanded_W_m_; }

 private:
  HandsOnLimits limits_;
  core::Vec3 commanded_W_m_ = core::Vec3::Zero();  // accumulated page displacement, W, m
  sim::HandsOnInput input_;
  double twist_ = 0.0;         // −1 … 1, roll rate command (q7)
  double yaw_ = 0.0;           // −1 … 1, yaw rate command (q8)
  int64_t last_hand_ns_ = -1;  // last hands-on message, session clock
};

}  // namespace openmaster::session
