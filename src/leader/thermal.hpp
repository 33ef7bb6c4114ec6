#pragma once
// Wrist-motor thermal model and protection (one per motor, 200 Hz, no allocation per update).
//
//   P = I²·R                         copper loss from the true (drive-reported) current, W
//   C·dT/dt = P − (T − T_amb)/R_th    first-order case temperature, °C
//
// plus the current-flow duty and the mean copper loss over a fixed sliding window, and a
// protection state: kNormal → kDerating (T ≥ derate_start_c: the current limit falls linearly
// towards derate_min_fraction) → kCutOff (T ≥ cutoff_c: output 0). Each state is left only
// hysteresis_c below its entry temperature. Parameters and what they reproduce: docs/leader.md.

#include <cstdint>
#include <vector>

#include "leader/config.hpp"

namespace openmaster::leader {

enum class ThermalState : uint8_t { kNormal, kDerating, kCutOff };
const char* thermal_state_name(ThermalState s);

struct ThermalStatus {
  ThermalState state = ThermalState::kNormal;
  double estimate_c = 0.0;      // model case temperature, °C
  double protect_c = 0.0;       // temperature the protection acts on, °C
  double copper_loss_w = 0.0;   // instantaneous I²R, W
  double mean_loss_w = 0.0;     // mean I²R over the window, W
  double duty = 0.0;            // share of window samples with current flowing, 0…1
  double limit_fraction = 1.0;  // multiplier of the current limit, 0…1
};

class ThermalModel {
 public:
  // Allocates the window (duty_window_s · rate_hz samples). Throws core::ConfigError if invalid.
  ThermalModel(const ThermalConfig& config, double rate_hz);

  // Restarts the estimate at `temperature_c` and clears the window.
  void reset(double temperature_c);
  // One step of dt_s with the true motor current `current_a` (A); `reported_c` is the drive's
  // temperature (NaN if unknown). No allocation.
  const ThermalStatus& update(double current_a, double dt_s, double reported_c) noexcept;

  [[nodiscard]] const ThermalStatus& status() const { return status_; }
  [[nodiscard]] const ThermalConfig& config() const { return config_; }
  // Steady-state temperature under a constant true current, °C.
  [[nodiscard]] double steady_state_c(double current_a) const;

 private:
  ThermalConfig config_;
  ThermalStatus status_;
  std::vector<float> loss_window_;    // W, ring
  std::vector<uint8_t> flow_window_;  // 0/1, ring
  std::size_t head_ = 0, filled_ = 0;
  double loss_sum_ = 0.0;
  int64_t flow_count_ = 0;
};

}  // namespace openmaster::leader
