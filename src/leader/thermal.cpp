#include "leader/thermal.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/config.hpp"

namespace openmaster::leader {

const char* thermal_state_name(ThermalState s) {
  switch (s) {
    case ThermalState::kNormal:
      return "normal";
    case ThermalState::kDerating:
      return "derating";
    case ThermalState::kCutOff:
      return "cut_off";
  }
  return "?";
}

ThermalModel::ThermalModel(const ThermalConfig& config, double rate_hz) : config_(config) {
  if (!(rate_hz > 0.0)) {
    throw core::ConfigError("ThermalModel: rate_hz: expected > 0, got " + std::to_string(rate_hz));
  }
  const double n = std::round(config.duty_window_s * rate_hz);
  if (!(n >= 1.0) || n > 1e7) {
    throw core::ConfigError("ThermalModel: thermal.duty_window_s: expected 1 … 1e7 samples, got " +
                            std::to_string(n));
  }
  loss_window_.assign(static_cast<std::size_t>(n), 0.0F);
  flow_window_.assign(static_cast<std::size_t>(n), 0);
  reset(config.initial_c);
}

void ThermalModel::reset(double temperature_c) {
  status_ = ThermalStatus{};
  status_.estimate_c = temperature_c;
  status_.protect_c = temperature_c;
  std::fill(loss_window_.begin(), loss_window_.end(), 0.0F);
  std::fill(flow_window_.begin(), flow_window_.end(), 0);
  head_ = 0;
  filled_ = 0;
  loss_sum_ = 0.0;
  flow_count_ = 0;
}

double ThermalModel::steady_state_c(double current_a) const {
  return config_.ambient_c + current_a * current_a * config_.winding_resistance_ohm *
                                 config_.thermal_resistance_k_per_w;
}

const ThermalStatus& ThermalModel::update(double current_a, double dt_s,
                                          double reported_c) noexcept {
  const auto& c = config_;
  const double i = std::isfinite(current_a) ? std::abs(current_a) : 0.0;
  const double p = i * i * c.winding_resistance_ohm;
  status_.copper_loss_w = p;

  // Exact discretisation of the first-order model for a constant P over dt.
  if (dt_s > 0.0) {
    const double tau = c.thermal_resistance_k_per_w * c.thermal_capacitance_j_per_k;
    const double t_inf = c.ambient_c + p * c.thermal_resistance_k_per_w;
    status_.estimate_c = t_inf + (status_.estimate_c - t_inf) * std::exp(-dt_s / tau);
  }

  // Sliding window (ring): duty and mean loss.
  const uint8_t flowing = i > c.duty_threshold_a ? 1 : 0;
  if (filled_ == loss_window_.size()) {
    loss_sum_ -= loss_window_[head_];
    flow_count_ -= flow_window_[head_];
  } else {
    ++filled_;
  }
  loss_window_[head_] = static_cast<float>(p);
  flow_window_[head_] = flowing;
  loss_sum_ += static_cast<float>(p);
  flow_count_ += flowing;
  head_ = (head_ + 1) % loss_window_.size();
  status_.mean_loss_w = std::max(0.0, loss_sum_ / static_cast<double>(filled_));
  status_.duty = static_cast<double>(flow_count_) / static_cast<double>(filled_);

  // Protection.
  double t = status_.estimate_c;
  if (c.use_reported_temperature && std::isfinite(reported_c)) t = std::max(t, reported_c);
  status_.protect_c = t;
  switch (status_.state) {
    case ThermalState::kNormal:
      if (t >= c.cutoff_c) {
        status_.state = ThermalState::kCutOff;
      } else if (t >= c.derate_start_c) {
        status_.state = ThermalState::kDerating;
      }
      break;
    case ThermalState::kDerating:
      if (t >= c.cutoff_c) {
        status_.state = ThermalState::kCutOff;
      } else if (t < c.derate_start_c - c.hysteresis_c) {
        status_.state = ThermalState::kNormal;
      }
      break;
    case ThermalState::kCutOff:
      if (t < c.cutoff_c - c.hysteresis_c) {
        status_.state = t >= c.derate_start_c - c.hysteresis_c ? ThermalState::kDerating
                                                               : ThermalState::kNormal;
      }
      break;
  }
  switch (status_.state) {
    case ThermalState::kNormal:
      status_.limit_fraction = 1.0;
      break;
    case ThermalState::kDerating: {
      const double span = c.cutoff_c - c.derate_start_c;
      const double x = span > 0.0 ? std::clamp((t - c.derate_start_c) / span, 0.0, 1.0) : 1.0;
      status_.limit_fraction = 1.0 - x * (1.0 - c.derate_min_fraction);
      break;
    }
    case ThermalState::kCutOff:
      status_.limit_fraction = 0.0;
      break;
  }
  return status_;
}

}  // namespace openmaster::leader
