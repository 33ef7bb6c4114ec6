#include "sim/leader_motor.hpp"

#include <algorithm>
#include <cmath>

namespace openmaster::sim {

WristMotorModel::WristMotorModel(const WristMotorConfig& config) : config_(config) { reset(); }

void WristMotorModel::reset() noexcept {
  commanded_a_ = 0.0;
  delivered_a_ = 0.0;
  temperature_c_ = config_.initial_c;
  peak_c_ = temperature_c_;
  tripped_ = false;
  energy_j_ = 0.0;
  on_time_s_ = 0.0;
  elapsed_s_ = 0.0;
}

void WristMotorModel::command(double current_a) noexcept {
  if (!std::isfinite(current_a)) current_a = 0.0;
  commanded_a_ = std::clamp(current_a, -config_.current_limit_a, config_.current_limit_a);
  delivered_a_ = tripped_ ? 0.0 : config_.delivered_ratio * commanded_a_;
}

void WristMotorModel::step(double dt_s) noexcept {
  const double p = copper_loss_w();
  const double tau = config_.thermal_capacity_j_per_k * config_.thermal_resistance_k_per_w;
  const double t_inf = config_.ambient_c + p * config_.thermal_resistance_k_per_w;
  temperature_c_ = t_inf + (temperature_c_ - t_inf) * std::exp(-dt_s / tau);
  peak_c_ = std::max(peak_c_, temperature_c_);
  energy_j_ += p * dt_s;
  if (std::abs(delivered_a_) > kCurrentFlowThresholdA) on_time_s_ += dt_s;
  elapsed_s_ += dt_s;
  if (temperature_c_ >= config_.drive_trip_c) {
    tripped_ = true;
    delivered_a_ = 0.0;
  }
}

void WristMotorModel::clear_trip() noexcept {
  if (temperature_c_ < config_.drive_trip_c - 5.0) tripped_ = false;
}

}  // namespace openmaster::sim
