#include "devices/emulator_mf4005.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/units.hpp"

namespace openmaster::devices {

Mf4005Emulator::Mf4005Emulator(Mf4005EmulatorConfig config, VirtualCanBus& bus, int64_t start_ns)
    : config_(config), now_ns_(start_ns) {
  if (config_.motor_id < 1 || config_.motor_id > 32) {
    throw std::invalid_argument("MF4005 emulator: motor_id must be 1…32");
  }
  angle_ = config_.angle0_rad;
  temperature_c_ = config_.ambient_c;
  endpoint_ = bus.open("mf4005-emulator-" + std::to_string(config_.motor_id));
  const std::array<CanFilter, 1> filters{
      {{mf4005::kCommandBase + static_cast<uint32_t>(config_.motor_id), 0x7FF, false}}};
  endpoint_->set_filters(filters);
  endpoint_->set_listener(this);
}

Mf4005Emulator::~Mf4005Emulator() { endpoint_->set_listener(nullptr); }

CanFrame Mf4005Emulator::common_reply(uint8_t cmd) const {
  const uint32_t rid = static_cast<uint32_t>(config_.reply_id_base + config_.motor_id);
  const double reported =
      plant_ != nullptr ? plant_current_a_ : (on_ ? config_.reported_ratio * iq_cmd_a_ : 0.0);
  const double counts = std::ldexp(1.0, config_.encoder_bits);
  double turn = std::fmod(angle_, core::kTwoPi);
  if (turn < 0) turn += core::kTwoPi;
  const auto enc =
      static_cast<uint16_t>(std::min(counts - 1.0, std::floor(turn / core::kTwoPi * counts)));
  return mf4005::encode_common_reply(rid, cmd, temperature_c_, reported, core::rad_to_deg(speed_),
                                     enc);
}

void Mf4005Emulator::on_frame(const CanFrame& f) noexcept {
  CanFrame reply;
  {
    std::lock_guard lock(mutex_);
    if (!f.is_standard_data(8) || silent_) return;
    ++counters_.commands;
    pull_plant();
    const uint32_t rid = static_cast<uint32_t>(config_.reply_id_base + config_.motor_id);
    const uint8_t cmd = f.data[0];
    switch (cmd) {
      case mf4005::kCmdMotorOff:
        ++counters_.motor_off;
        on_ = false;
        set_iq(0.0);
        multi_turn_offset_rad_ = angle_ - std::fmod(angle_, core::kTwoPi);
        reply = mf4005::encode_echo(rid, cmd);
        break;
      case mf4005::kCmdMotorOn:
        ++counters_.motor_on;
        if (errors_ == 0) on_ = true;
        reply = mf4005::encode_echo(rid, cmd);
        break;
      case mf4005::kCmdMotorStop:
        set_iq(0.0);
        reply = mf4005::encode_echo(rid, cmd);
        break;
      case mf4005::kCmdTorque: {
        ++counters_.torque_commands;
        const auto lsb = static_cast<int16_t>(f.data[4] | (f.data[5] << 8));
        if (on_) set_iq(std::clamp<int>(lsb, -2048, 2048) * mf4005::kAmpsPerLsb);
        reply = common_reply(cmd);
        break;
      }
      case mf4005::kCmdReadStatus2:
        reply = common_reply(cmd);
        break;
      case mf4005::kCmdClearErrors:
        ++counters_.clear_requests;
        if (!cause_present_) errors_ = 0;
        [[fallthrough]];
      case mf4005::kCmdReadStatus1:
        reply = mf4005::encode_status1_reply(
            rid, cmd,
            mf4005::resolve_layout(config_.status_layout,
                                   static_cast<uint32_t>(config_.reply_id_base)),
            temperature_c_, config_.bus_voltage_v, on_ ? std::abs(iq_cmd_a_) * 0.3 : 0.0, !on_,
            errors_);
        break;
      case mf4005::kCmdReadMultiTurn: {
        const double centideg = core::rad_to_deg(angle_ - multi_turn_offset_rad_) * 100.0;
        reply = mf4005::encode_multi_turn_reply(rid, static_cast<int64_t>(std::llround(centideg)));
        break;
      }
      default:
        return;  // not emulated: no reply
    }
  }
  if (endpoint_->send(reply)) {
    std::lock_guard lock(mutex_);
    ++counters_.replies;
  }
}

void Mf4005Emulator::set_iq(double iq_a) {
  iq_cmd_a_ = iq_a;
  if (plant_ != nullptr) plant_->command(iq_a);
}

void Mf4005Emulator::pull_plant() {
  if (plant_ == nullptr) return;
  const Mf4005PlantState s = plant_->state();
  angle_ = s.angle_rad;
  speed_ = s.speed_rad_s;
  plant_current_a_ = on_ ? s.current_a : 0.0;
  temperature_c_ = s.temperature_c;
}

void Mf4005Emulator::set_plant(Mf4005Plant* plant) {
  std::lock_guard lock(mutex_);
  plant_ = plant;
  if (plant_ != nullptr) {
    plant_->command(on_ ? iq_cmd_a_ : 0.0);
    pull_plant();
  }
}

void Mf4005Emulator::step(int64_t now_ns) {
  std::lock_guard lock(mutex_);
  if (plant_ != nullptr) {  // the external plant advances itself
    now_ns_ = now_ns;
    return;
  }
  while (now_ns_ < now_ns) {
    const int64_t dt_ns = std::min<int64_t>(250'000, now_ns - now_ns_);
    const double dt = static_cast<double>(dt_ns) * 1e-9;
    const double i = on_ ? config_.reported_ratio * iq_cmd_a_ : 0.0;
    const double tau = config_.kt_nm_per_a * i + tau_ext_ - config_.damping_nms * speed_;
    speed_ += tau / config_.inertia_kgm2 * dt;
    angle_ += speed_ * dt;
    const double p = i * i * config_.winding_resistance_ohm;
    const double t_eq = config_.ambient_c + config_.thermal_resistance_c_per_w * p;
    temperature_c_ += (t_eq - temperature_c_) * dt / config_.thermal_time_constant_s;
    now_ns_ += dt_ns;
  }
}

void Mf4005Emulator::inject_error(uint8_t bits, bool persistent) {
  std::lock_guard lock(mutex_);
  errors_ |= bits;
  cause_present_ = persistent;
  on_ = false;
  set_iq(0.0);
}
void Mf4005Emulator::remove_error_cause() {
  std::lock_guard lock(mutex_);
  cause_present_ = false;
}
void Mf4005Emulator::set_silent(bool silent) {
  std::lock_guard lock(mutex_);
  silent_ = silent;
}
void Mf4005Emulator::set_external_torque(double tau_nm) {
  std::lock_guard lock(mutex_);
  tau_ext_ = tau_nm;
}
bool Mf4005Emulator::motor_on() const {
  std::lock_guard lock(mutex_);
  return on_;
}
double Mf4005Emulator::commanded_current_a() const {
  std::lock_guard lock(mutex_);
  return iq_cmd_a_;
}
double Mf4005Emulator::angle_rad() const {
  std::lock_guard lock(mutex_);
  return angle_;
}
double Mf4005Emulator::temperature_c() const {
  std::lock_guard lock(mutex_);
  return temperature_c_;
}
uint8_t Mf4005Emulator::error_bits() const {
  std::lock_guard lock(mutex_);
  return errors_;
}
Mf4005EmulatorCounters Mf4005Emulator::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

}  // namespace openmaster::devices
