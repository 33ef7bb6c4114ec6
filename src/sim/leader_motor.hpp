#pragma once
// Motor models of the simulated leader rig.
//
// WristMotorModel — one direct-drive wrist servo (MF4005 class) under current (iq) control:
//   commanded current i_cmd (A, motor sign) → clamped to ±current_limit_a →
//   delivered current i = delivered_ratio · i_cmd (the paper measured 0.631 ± 0.022 between the
//   drive-reported and the commanded current) → shaft torque τ = K_t · i.
//   Copper loss P = R_w · i² (W). Case temperature: one thermal node,
//   C · dT/dt = P − (T − T_amb) / R_th, integrated exactly over each step.
//   The defaults reproduce the paper's observations: holding with ≈1.35 W per motor (the
//   current-on controller's 2.7 W for the pair) heats the case 37 → 52 °C within 2 min, and a
//   motion-gated controller's ≈0.15 W per motor keeps it at ≈36 °C. The drive's own
//   over-temperature trip (drive_trip_c) is far above the 48 °C protection, which is the
//   controller's job.

#include <cstdint>

namespace openmaster::sim {

struct WristMotorConfig {
  double kt_nm_per_a = 0.0613;            // N·m/A, torque per delivered current
  double delivered_ratio = 0.631;         // delivered (drive-reported) / commanded current, 1
  double current_limit_a = 1.5;           // A, per-axis clamp on the commanded current
  double winding_resistance_ohm = 1.5;    // Ω: 1.5 A commanded → 1.34 W (paper: 2.7 W per pair)
  double thermal_capacity_j_per_k = 6.9;  // J/K, case + winding node
  double thermal_resistance_k_per_w = 27.0;       // K/W, case to ambient
  double ambient_c = 32.0;                        // °C, air inside the console
  double initial_c = 37.0;                        // °C, case temperature at start
  double drive_trip_c = 80.0;                     // °C, drive's own over-temperature error (bit 3)
  double current_lsb_a = 33.0 / 4096.0;           // A, resolution of the reported current
  double speed_lsb_rad_s = 0.017453292519943295;  // rad/s (1 dps), reported speed resolution
  double angle_lsb_rad = 1.7453292519943295e-4;   // rad (0.01°), reported multi-turn angle
  template <class V>
  void visit(V& v) {
    v("kt_nm_per_a", kt_nm_per_a);
    v("delivered_ratio", delivered_ratio);
    v("current_limit_a", current_limit_a);
    v("winding_resistance_ohm", winding_resistance_ohm);
    v("thermal_capacity_j_per_k", thermal_capacity_j_per_k);
    v("thermal_resistance_k_per_w", thermal_resistance_k_per_w);
    v("ambient_c", ambient_c);
    v("initial_c", initial_c);
    v("drive_trip_c", drive_trip_c);
    v("current_lsb_a", current_lsb_a);
    v("speed_lsb_rad_s", speed_lsb_rad_s);
    v("angle_lsb_rad", angle_lsb_rad);
  }
};

class WristMotorModel {
 public:
  explicit WristMotorModel(const WristMotorConfig& config = {});

  // Commanded current, A (clamped to the limit). Zero while tripped.
  void command(double current_a) noexcept;
  // Advances the electrical/thermal state by dt_s (exact first-order solution). Allocation-free.
  void step(double dt_s) noexcept;
  void reset() noexcept;

  [[nodiscard]] double commanded_a() const noexcept { return commanded_a_; }
  [[nodiscard]] double delivered_a() const noexcept { return delivered_a_; }
  [[nodiscard]] double torque_nm() const noexcept { return config_.kt_nm_per_a * delivered_a_; }
  [[nodiscard]] double copper_loss_w() const noexcept {
    return config_.winding_resistance_ohm * delivered_a_ * delivered_a_;
  }
  [[nodiscard]] double temperature_c() const noexcept { return temperature_c_; }
  // Highest case temperature since reset, °C (checked every step).
  [[nodiscard]] double peak_temperature_c() const noexcept { return peak_c_; }
  [[nodiscard]] bool tripped() const noexcept { return tripped_; }
  // Integrals since reset: copper energy (J), time with nonzero delivered current (s), time (s).
  [[nodiscard]] double copper_energy_j() const noexcept { return energy_j_; }
  [[nodiscard]] double current_on_time_s() const noexcept { return on_time_s_; }
  [[nodiscard]] double elapsed_s() const noexcept { return elapsed_s_; }
  // Threshold below which the delivered current counts as "no current flowing", A.
  static constexpr double kCurrentFlowThresholdA = 1e-3;
  void clear_trip() noexcept;
  [[nodiscard]] const WristMotorConfig& config() const noexcept { return config_; }

 private:
  WristMotorConfig config_;
  double commanded_a_ = 0.0;
  double delivered_a_ = 0.0;
  double temperature_c_ = 0.0;
  double peak_c_ = 0.0;
  bool tripped_ = false;
  double energy_j_ = 0.0;
  double on_time_s_ = 0.0;
  double elapsed_s_ = 0.0;
};

}  // namespace openmaster::sim
