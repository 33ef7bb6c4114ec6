#include "devices/mf4005_motor.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace openmaster::devices {

namespace {
constexpr int64_t kNsPerMs = 1'000'000;
std::string hex_id(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof(b), "0x%X", v);
  return b;
}
}  // namespace

Mf4005Motor::Mf4005Motor(Mf4005Config config, CanBus& bus, const core::Clock& clock)
    : config_(std::move(config)), bus_(bus), clock_(clock) {}

void Mf4005Motor::handle(const CanFrame& f) noexcept {
  if (f.error()) return;
  if (f.id != reply_id() || f.extended()) {
    ++counters_.foreign;  // before set_filters() took effect, or another node's traffic
    return;
  }
  mf4005::Reply r;
  if (!mf4005::decode_reply(f, id(), static_cast<uint32_t>(config_.reply_id_base), layout_, r)) {
    ++counters_.malformed;
    return;
  }
  ++counters_.replies;
  last_reply_ns_ = std::max(last_reply_ns_, f.stamp_ns);
  last_ = r;
  const double s = config_.sign;
  if (r.has_common) {
    const double enc = static_cast<double>(r.encoder);
    if (!have_encoder0_) {
      encoder0_ = enc;
      unwrap_.reset();
      have_encoder0_ = true;
    }
    const double counts = unwrap_.update(enc) - encoder0_;
    feedback_.angle_rad = s * (angle0_rad_ + counts / counts_per_turn_ * core::kTwoPi);
    feedback_.velocity_rad_s = s * core::deg_to_rad(r.speed_dps);
    feedback_.current_a = s * r.iq_a;
    feedback_.temperature_c = r.temperature_c;
    feedback_.stamp_ns = f.stamp_ns;
    has_feedback_ = true;
  }
  if (r.has_status) {
    feedback_.temperature_c = r.temperature_c;
    feedback_.error_bits = r.error_bits;
    bus_voltage_v_ = r.bus_voltage_v;
    if (r.error_bits != 0 && state_ == DeviceState::kActive) {
      enter_fault(mf4005_fault::kDriveErrorBase | r.error_bits,
                  "MF4005 drive reports error bits (motor switched off)");
    }
  }
  if (r.has_multi_turn) {
    angle0_rad_ = core::deg_to_rad(static_cast<double>(r.multi_turn_centideg) * 0.01);
    have_encoder0_ = false;  // the next encoder reading re-anchors the unwrapping
  }
}

void Mf4005Motor::drain() noexcept {
  CanFrame f;
  while (bus_.receive(f)) handle(f);
}

bool Mf4005Motor::request(uint8_t cmd, mf4005::Reply& reply) {
  drain();
  if (!bus_.send(mf4005::encode_simple(cmd, id()))) return false;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.reply_timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    CanFrame f;
    if (!bus_.wait_receive(f, 2 * kNsPerMs)) continue;
    handle(f);
    if (f.id == reply_id() && f.dlc == 8 && f.data[0] == cmd) {
      reply = last_;
      return true;
    }
  }
  return false;
}

void Mf4005Motor::configure() {
  const std::string at = "MF4005 '" + config_.name + "' (ID " + std::to_string(config_.motor_id) +
                         ") on " + bus_.name();
  if (config_.motor_id < 1 || config_.motor_id > 32) {
    throw std::invalid_argument(at + ": motor_id must be 1…32, got " +
                                std::to_string(config_.motor_id));
  }
  if (config_.reply_id_base != 0x140 && config_.reply_id_base != 0x180) {
    throw std::invalid_argument(at + ": reply_id_base must be 0x140 (320) or 0x180 (384), got " +
                                std::to_string(config_.reply_id_base));
  }
  if (config_.sign != 1.0 && config_.sign != -1.0) {
    throw std::invalid_argument(at + ": sign must be 1 or -1, got " + std::to_string(config_.sign));
  }
  if (!(config_.current_limit_a > 0.0) || config_.current_limit_a > 16.5) {
    throw std::invalid_argument(at + ": current_limit_a must be in (0, 16.5] A, got " +
                                std::to_string(config_.current_limit_a));
  }
  if (config_.host_gap_ms <= 0) {
    throw std::invalid_argument(at + ": host_gap_ms must be > 0, got " +
                                std::to_string(config_.host_gap_ms));
  }
  if (config_.encoder_bits < 10 || config_.encoder_bits > 16) {
    throw std::invalid_argument(at + ": encoder_bits must be 10…16 (0x9C carries uint16), got " +
                                std::to_string(config_.encoder_bits));
  }
  if (config_.status_every_n_writes < 1) {
    throw std::invalid_argument(at + ": status_every_n_writes must be ≥ 1");
  }
  const auto base = static_cast<uint32_t>(config_.reply_id_base);
  const mf4005::StatusLayout generation = mf4005::layout_for_reply_base(base);
  if (config_.status_layout != mf4005::StatusLayout::kAuto && config_.status_layout != generation) {
    throw std::invalid_argument(
        at + ": status_layout " + mf4005::status_layout_name(config_.status_layout) +
        " is not the layout of reply_id_base " + hex_id(base) + " (that generation's is " +
        mf4005::status_layout_name(generation) + "; leave status_layout at auto)");
  }
  layout_ = generation;
  counts_per_turn_ = std::ldexp(1.0, config_.encoder_bits);
  unwrap_ = core::AngleUnwrapper(counts_per_turn_);
  // Which generation the drive speaks: listen on both reply IDs for the status reply.
  const uint32_t other_base = base == 0x140 ? 0x180 : 0x140;
  const std::array<CanFilter, 2> both{
      {{reply_id(), 0x7FF, false}, {other_base + id(), 0x7FF, false}}};
  bus_.set_filters(both);
  drain();
  if (bus_.send(mf4005::encode_simple(mf4005::kCmdReadStatus1, id()))) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.reply_timeout_ms);
    CanFrame f;
    while (std::chrono::steady_clock::now() < deadline) {
      if (!bus_.wait_receive(f, 2 * kNsPerMs)) continue;
      if (f.id == other_base + id() && f.is_standard_data(8) &&
          f.data[0] == mf4005::kCmdReadStatus1) {
        throw std::runtime_error(
            at + ": the drive replies on " + hex_id(f.id) + " (reply_id_base " +
            hex_id(other_base) + ", status layout " +
            mf4005::status_layout_name(mf4005::layout_for_reply_base(other_base)) +
            ") but the configuration names reply_id_base " + hex_id(base) + " (" +
            std::to_string(base) + "): set reply_id_base: " + std::to_string(other_base));
      }
      handle(f);
      if (f.id == reply_id()) break;
    }
  }
  const std::array<CanFilter, 1> filters{{{reply_id(), 0x7FF, false}}};
  bus_.set_filters(filters);
  mf4005::Reply r;
  if (!request(mf4005::kCmdReadStatus1, r)) {
    throw std::runtime_error(at + ": no reply to status request 0x9A on ID " + hex_id(reply_id()) +
                             " or " + hex_id(other_base + id()) + " within " +
                             std::to_string(config_.reply_timeout_ms) + " ms (powered? ID?)");
  }
  if (r.error_bits != 0) {
    char bits_hex[8];
    std::snprintf(bits_hex, sizeof(bits_hex), "0x%02X", r.error_bits);
    throw std::runtime_error(at + ": drive reports error bits " + std::string(bits_hex) +
                             " (clear them with clear_fault() once the cause is gone)");
  }
  if (!request(mf4005::kCmdReadMultiTurn, r) || !request(mf4005::kCmdReadStatus2, r)) {
    throw std::runtime_error(at + ": no reply to the angle requests 0x92/0x9C");
  }
  state_ = DeviceState::kInactive;
  fault_ = {};
}

void Mf4005Motor::activate() {
  const std::string at = "MF4005 '" + config_.name + "'";
  if (state_ != DeviceState::kInactive) {
    throw std::logic_error(at + ": activate() needs state inactive, state is " +
                           device_state_name(state_));
  }
  mf4005::Reply r;
  if (!request(mf4005::kCmdMotorOn, r)) {
    throw std::runtime_error(at + ": no echo to motor-on 0x88 within " +
                             std::to_string(config_.reply_timeout_ms) + " ms");
  }
  last_reply_ns_ = clock_.now_ns();
  absence_.start(last_reply_ns_, int64_t{config_.host_gap_ms} * kNsPerMs);
  reply_.start(last_reply_ns_);
  writes_since_status_ = 0;
  state_ = DeviceState::kActive;
  fault_ = {};
}

void Mf4005Motor::enter_fault(uint32_t code, const char* what) noexcept {
  if (!bus_.send(mf4005::encode_simple(mf4005::kCmdMotorOff, id()))) ++counters_.tx_failed;
  state_ = DeviceState::kFault;
  fault_ = Fault{code, what};
}

bool Mf4005Motor::read(WristFeedback& out) noexcept {
  if (state_ == DeviceState::kUnconfigured) return false;
  drain();
  const int64_t now = clock_.now_ns();
  reply_.note(last_reply_ns_, absence_);
  absence_.tick(now);
  if (state_ == DeviceState::kActive) {
    const CanBusState bs = bus_.bus_state();
    if (bs == CanBusState::kBusOff || bs == CanBusState::kDown) {
      enter_fault(mf4005_fault::kBus, "MF4005 CAN bus off or down");
    } else if (reply_.age_ns(now, 0, absence_) > config_.watchdog_ms * kNsPerMs) {
      enter_fault(mf4005_fault::kNoReply, "MF4005 reply timeout (watchdog)");
    }
  }
  if (!has_feedback_) return false;
  out = feedback_;
  return true;
}

bool Mf4005Motor::write_current(double current_a) noexcept {
  if (state_ != DeviceState::kActive) return false;
  double i = std::isfinite(current_a) ? current_a : 0.0;
  if (std::abs(i) > config_.current_limit_a) {
    i = std::clamp(i, -config_.current_limit_a, config_.current_limit_a);
    ++counters_.clamped;
  }
  ++counters_.writes;
  bool ok = bus_.send(mf4005::encode_torque(id(), config_.sign * i));
  if (++writes_since_status_ >= config_.status_every_n_writes) {
    writes_since_status_ = 0;
    ok = bus_.send(mf4005::encode_simple(mf4005::kCmdReadStatus1, id())) && ok;
  }
  if (!ok) ++counters_.tx_failed;
  return ok;
}

void Mf4005Motor::deactivate() noexcept {
  if (state_ == DeviceState::kUnconfigured) return;
  bool ok = bus_.send(mf4005::encode_torque(id(), 0.0));
  ok = bus_.send(mf4005::encode_simple(mf4005::kCmdMotorStop, id())) && ok;
  if (!ok) ++counters_.tx_failed;
  if (state_ == DeviceState::kActive) state_ = DeviceState::kInactive;
}

void Mf4005Motor::motor_off() noexcept {
  if (state_ == DeviceState::kUnconfigured) return;
  if (!bus_.send(mf4005::encode_simple(mf4005::kCmdMotorOff, id()))) ++counters_.tx_failed;
  // Off clears the drive's multi-turn count: the angle must be read again (configure()).
  state_ = DeviceState::kUnconfigured;
}

bool Mf4005Motor::clear_fault() noexcept {
  if (state_ != DeviceState::kFault) return state_ == DeviceState::kInactive;
  try {
    mf4005::Reply r;
    if (!request(mf4005::kCmdClearErrors, r) || r.error_bits != 0) return false;
  } catch (...) {
    return false;
  }
  state_ = DeviceState::kInactive;
  fault_ = {};
  return true;
}

}  // namespace openmaster::devices
