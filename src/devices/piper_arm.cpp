#include "devices/piper_arm.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string_view>

namespace openmaster::devices {

namespace {
constexpr int64_t kNsPerMs = 1'000'000;
std::string where(const PiperConfig& c, const CanBus& b) {
  return "PiPER '" + c.name + "' on " + b.name();
}
}  // namespace

PiperArm::PiperArm(PiperConfig config, CanBus& bus, const core::Clock& clock)
    : config_(std::move(config)), bus_(bus), clock_(clock) {}

void PiperArm::decode(const CanFrame& f) noexcept {
  if (f.error()) {
    ++counters_.error_frames;
    return;
  }
  int index = 0;
  switch (piper::decode_feedback(f, image_, index)) {
    case piper::FrameKind::kUnknown:
      ++counters_.unknown;
      break;
    case piper::FrameKind::kMalformed:
      ++counters_.malformed;
      break;
    default:
      ++counters_.frames;
      break;
  }
}

void PiperArm::drain() noexcept {
  CanFrame f;
  while (bus_.receive(f)) decode(f);
}

void PiperArm::configure() {
  const std::string at = where(config_, bus_);
  if (config_.install_position < 0 || config_.install_position > 3) {
    throw std::invalid_argument(at + ": install_position must be 0…3, got " +
                                std::to_string(config_.install_position));
  }
  if (config_.host_gap_ms <= 0) {
    throw std::invalid_argument(at + ": host_gap_ms must be > 0, got " +
                                std::to_string(config_.host_gap_ms));
  }
  for (int j = 0; j < kArmJoints; ++j) {
    const double lim = config_.torque_limit_nm[static_cast<std::size_t>(j)];
    if (!(lim >= 0.0) || !std::isfinite(lim)) {
      throw std::invalid_argument(at + ": torque_limit_nm[" + std::to_string(j) +
                                  "] must be a finite value ≥ 0, got " + std::to_string(lim));
    }
    const int lvl = config_.collision_level[static_cast<std::size_t>(j)];
    if (lvl < 0 || lvl > 8) {
      throw std::invalid_argument(at + ": collision_level[" + std::to_string(j) +
                                  "] must be 0 (off) … 8, got " + std::to_string(lvl));
    }
  }
  const std::array<CanFilter, 5> filters{{{0x2A0, 0x7F0, false},
                                          {0x250, 0x7F0, false},
                                          {0x260, 0x7F0, false},
                                          {piper::kIdFirmware, 0x7FF, false},
                                          {piper::kIdCollisionReport, 0x7FF, false}}};
  bus_.set_filters(filters);
  std::optional<piper::FirmwareVersion> version;
  if (!config_.firmware_override.empty()) {
    version = piper::parse_firmware_version(config_.firmware_override);
    if (!version) {
      throw std::invalid_argument(at + ": firmware_override '" + config_.firmware_override +
                                  "' is not of the form S-V<major>.<minor>-<build>");
    }
  } else {
    image_.firmware_len = 0;
    if (!bus_.send(piper::encode_firmware_query())) {
      throw std::runtime_error(at + ": cannot send the firmware query (bus " +
                               can_bus_state_name(bus_.bus_state()) + ")");
    }
    const int64_t deadline = clock_.now_ns() + config_.firmware_timeout_ms * kNsPerMs;
    const auto wall_deadline =
        std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.firmware_timeout_ms);
    // The query again every 100 ms while no byte of the reply has come (a query lost on the way,
    // e.g. by an adapter still settling after it opened the channel); once the reply has begun,
    // it is not asked again (a second reply would run into the first).
    constexpr auto kQueryAgain = std::chrono::milliseconds(100);
    auto queried = std::chrono::steady_clock::now();
    while (!version) {
      if (image_.firmware_len == 0 && std::chrono::steady_clock::now() - queried >= kQueryAgain) {
        (void)bus_.send(piper::encode_firmware_query());
        queried = std::chrono::steady_clock::now();
      }
      CanFrame f;
      if (bus_.wait_receive(f, 5 * kNsPerMs)) {
        decode(f);
        version = piper::parse_firmware_version(
            std::string_view(image_.firmware_text.data(), image_.firmware_len));
        // the version may still be incomplete (e.g. "S-V1.8-1" of "S-V1.8-10"): wait for the
        // next frame unless the text after it shows the build number ended
        if (version) {
          const std::string_view text(image_.firmware_text.data(), image_.firmware_len);
          const std::size_t end = text.find("S-V");
          std::size_t pos = end + 3;
          while (pos < text.size() && (std::isdigit(static_cast<unsigned char>(text[pos])) ||
                                       text[pos] == '.' || text[pos] == '-')) {
            ++pos;
          }
          if (pos >= text.size() && std::chrono::steady_clock::now() < wall_deadline &&
              clock_.now_ns() < deadline) {
            CanFrame next;
            if (bus_.wait_receive(next, 20 * kNsPerMs)) {
              decode(next);
              version = piper::parse_firmware_version(
                  std::string_view(image_.firmware_text.data(), image_.firmware_len));
            }
          }
        }
      }
      if (!version && (std::chrono::steady_clock::now() >= wall_deadline)) {
        throw std::runtime_error(at + ": no firmware reply on 0x4AF within " +
                                 std::to_string(config_.firmware_timeout_ms) +
                                 " ms (arm powered? CAN at 1 Mbit/s? right interface?)");
      }
    }
  }
  firmware_ = *version;
  codec_ = piper::make_mit_codec(firmware_, config_.variant, config_.round_to_nearest);
  state_ = DeviceState::kInactive;
  fault_ = {};
}

std::array<uint8_t, kArmJoints> PiperArm::set_collision_level(
    const std::array<uint8_t, kArmJoints>& level) {
  const std::string at = where(config_, bus_);
  if (!bus_.send(piper::encode_collision_level(level)) ||
      !bus_.send(piper::encode_collision_query())) {
    throw std::runtime_error(at + ": cannot send the collision-protection frames");
  }
  const int64_t stamp_before = image_.collision_stamp_ns;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.firmware_timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    CanFrame f;
    if (!bus_.wait_receive(f, 5 * kNsPerMs)) continue;
    decode(f);
    if (f.id == piper::kIdCollisionReport && image_.collision_stamp_ns != stamp_before) {
      if (image_.collision_level != level) {
        throw std::runtime_error(at + ": collision-protection level not applied (0x47B reports " +
                                 std::to_string(image_.collision_level[0]) + "… for joint 1)");
      }
      return image_.collision_level;
    }
  }
  throw std::runtime_error(at + ": no 0x47B collision-protection report within " +
                           std::to_string(config_.firmware_timeout_ms) + " ms");
}

void PiperArm::activate() {
  const std::string at = where(config_, bus_);
  if (state_ != DeviceState::kInactive) {
    throw std::logic_error(at + ": activate() needs state inactive, state is " +
                           device_state_name(state_));
  }
  if (config_.set_collision_level) {
    std::array<uint8_t, kArmJoints> levels{};
    for (std::size_t j = 0; j < kArmJoints; ++j) {
      levels[j] = static_cast<uint8_t>(config_.collision_level[j]);
    }
    drain();
    set_collision_level(levels);
  }
  activated_ns_ = clock_.now_ns();
  if (!bus_.send(piper::encode_enable(true)) ||
      !bus_.send(piper::encode_mit_mode(codec_, static_cast<uint8_t>(config_.install_position)))) {
    throw std::runtime_error(at + ": cannot send enable/mode frames (bus " +
                             can_bus_state_name(bus_.bus_state()) + ")");
  }
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(config_.enable_timeout_ms);
  uint8_t enabled_mask = 0;
  for (;;) {
    CanFrame f;
    if (bus_.wait_receive(f, 5 * kNsPerMs)) decode(f);
    enabled_mask = 0;
    for (std::size_t j = 0; j < kArmJoints; ++j) {
      if (image_.low_stamp_ns[j] >= activated_ns_ &&
          (image_.low[j].status & piper::low_speed_bits::kEnabled) != 0) {
        enabled_mask = static_cast<uint8_t>(enabled_mask | (1U << j));
      }
    }
    if (enabled_mask == 0x3F) break;
    if (std::chrono::steady_clock::now() >= deadline) {
      throw std::runtime_error(at + ": drives did not report enabled within " +
                               std::to_string(config_.enable_timeout_ms) +
                               " ms (enabled-joint bitmask " + std::to_string(enabled_mask) +
                               " of 63)");
    }
  }
  drain();
  activated_ns_ = clock_.now_ns();
  absence_.start(activated_ns_, int64_t{config_.host_gap_ms} * kNsPerMs);
  for (WatchedStream& w : streams_) w.start(std::numeric_limits<int64_t>::min());
  note_streams();
  state_ = DeviceState::kActive;
  fault_ = {};
}

bool PiperArm::complete() const noexcept {
  for (int64_t s : image_.angle_stamp_ns) {
    if (s < activated_ns_) return false;
  }
  for (int64_t s : image_.high_stamp_ns) {
    if (s < activated_ns_) return false;
  }
  return true;
}

void PiperArm::note_streams() noexcept {
  std::size_t k = 0;
  for (int64_t stamp : image_.angle_stamp_ns) streams_[k++].note(stamp, absence_);
  for (int64_t stamp : image_.high_stamp_ns) streams_[k++].note(stamp, absence_);
  for (int64_t stamp : image_.low_stamp_ns) streams_[k++].note(stamp, absence_);
  streams_[k].note(image_.status_stamp_ns, absence_);
}

const char* PiperArm::stale_stream(int64_t now_ns, bool discount_absence) const noexcept {
  const int64_t fb = config_.feedback_timeout_ms * kNsPerMs;
  const int64_t st = config_.status_timeout_ms * kNsPerMs;
  const int64_t lo = config_.low_speed_timeout_ms * kNsPerMs;
  // A frame never seen since activate counts from activate (grace of one timeout).
  std::size_t k = 0;
  const auto stale = [&](int64_t stamp, int64_t limit) {
    const WatchedStream& w = streams_[k++];
    const int64_t age = discount_absence ? w.age_ns(now_ns, activated_ns_, absence_)
                                         : now_ns - std::max(stamp, activated_ns_);
    return age > limit;
  };
  const char* what = nullptr;
  const auto check = [&](int64_t stamp, int64_t limit, const char* name) {
    if (stale(stamp, limit) && what == nullptr) what = name;
  };
  for (int64_t stamp : image_.angle_stamp_ns)
    check(stamp, fb, "PiPER feedback timeout (watchdog): joint angles 0x2A5-0x2A7");
  for (int64_t stamp : image_.high_stamp_ns)
    check(stamp, fb, "PiPER feedback timeout (watchdog): high-speed 0x251-0x256");
  for (int64_t stamp : image_.low_stamp_ns)
    check(stamp, lo, "PiPER feedback timeout (watchdog): low-speed 0x261-0x266");
  check(image_.status_stamp_ns, st, "PiPER feedback timeout (watchdog): status 0x2A1");
  return what;
}

void PiperArm::enter_fault(uint32_t code, const char* what) noexcept {
  send_zero_torque();
  state_ = DeviceState::kFault;
  fault_ = Fault{code, what};
}

bool PiperArm::read(ArmFeedback& out) noexcept {
  if (state_ == DeviceState::kUnconfigured) return false;
  drain();
  const int64_t now = clock_.now_ns();
  note_streams();
  absence_.tick(now);
  if (state_ == DeviceState::kActive) {
    const CanBusState bs = bus_.bus_state();
    if (bs == CanBusState::kBusOff || bs == CanBusState::kDown) {
      enter_fault(piper_fault::kBus, "PiPER CAN bus off or down");
    } else if (const char* stream = stale_stream(now, true); stream != nullptr) {
      enter_fault(piper_fault::kFeedbackTimeout, stream);
    } else if (image_.status_stamp_ns >= activated_ns_ && image_.status.arm_status == 1) {
      enter_fault(piper_fault::kEStop, "PiPER reports emergency stop");
    }
  }
  if (!complete()) return false;
  int64_t newest = -1;
  for (std::size_t j = 0; j < kArmJoints; ++j) {
    out.q_rad[j] = image_.angle_rad[j];
    out.qd_rad_s[j] = image_.high[j].speed_rad_s;
    out.current_a[j] = image_.high[j].current_a;
    out.effort_nm[j] = image_.high[j].current_a * piper::kTorqueConstantNmPerA[j];
    out.temperature_c[j] = image_.low[j].motor_temperature_c;
    newest = std::max(newest, image_.high_stamp_ns[j]);
  }
  for (int64_t s : image_.angle_stamp_ns) newest = std::max(newest, s);
  last_qd_ = out.qd_rad_s;
  out.stamp_ns = newest;
  uint32_t bits = 0;
  bool all_enabled = true;
  namespace lb = piper::low_speed_bits;
  for (std::size_t j = 0; j < kArmJoints; ++j) {
    const uint8_t s = image_.low[j].status;
    if ((s & lb::kEnabled) == 0) all_enabled = false;
    if ((s & (lb::kUnderVoltage | lb::kOverCurrent | lb::kDriverError | lb::kStall)) != 0) {
      bits |= arm_status::kJointError;
    }
    if ((s & (lb::kMotorOverTemp | lb::kDriverOverTemp)) != 0) bits |= arm_status::kOverTemperature;
    if ((s & lb::kCollision) != 0) bits |= arm_status::kCollision;
  }
  if (all_enabled) bits |= arm_status::kEnabled;
  const piper::ArmStatusFrame& st = image_.status;
  if (st.arm_status == 1) bits |= arm_status::kEStop;
  if (st.arm_status == 7) bits |= arm_status::kCollision;
  if (st.arm_status == 5 || st.comm_bits != 0) bits |= arm_status::kCommError;
  if (st.arm_status == 9) bits |= arm_status::kJointError;
  if (st.arm_status == 4 || st.limit_bits != 0) bits |= arm_status::kLimit;
  if (st.arm_status == 0x0E || st.arm_status == 0x0F) bits |= arm_status::kOverTemperature;
  if (bus_.bus_state() != CanBusState::kErrorActive) bits |= arm_status::kCommError;
  out.status_bits = bits;
  return true;
}

bool PiperArm::write(const MitCommand& command) noexcept {
  if (state_ != DeviceState::kActive) return false;
  bool ok = true;
  if (config_.send_mode_every_cycle) {
    ok =
        bus_.send(piper::encode_mit_mode(codec_, static_cast<uint8_t>(config_.install_position))) &&
        ok;
  }
  for (int j = 0; j < kArmJoints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    const double lim = std::min(config_.torque_limit_nm[k], codec_.physical_limit_nm(j));
    double tau = command.tau_ff_nm[k];
    if (!std::isfinite(tau)) tau = 0.0;
    if (std::abs(tau) > lim) {
      tau = std::clamp(tau, -lim, lim);
      ++counters_.clamped;
    }
    const piper::MitJointCommand c{command.p_des_rad[k], command.v_des_rad_s[k], command.kp[k],
                                   command.kd[k], tau};
    ok = bus_.send(piper::encode_mit(j, c, codec_)) && ok;
  }
  if (ok) {
    ++counters_.cycles;
  } else {
    ++counters_.tx_failed;
  }
  return ok;
}

void PiperArm::send_zero_torque() noexcept {
  for (int j = 0; j < kArmJoints; ++j) {
    const piper::MitJointCommand c{0.0, last_qd_[static_cast<std::size_t>(j)], 0.0, 0.0, 0.0};
    if (!bus_.send(piper::encode_mit(j, c, codec_))) ++counters_.tx_failed;
  }
}

void PiperArm::deactivate() noexcept {
  if (state_ == DeviceState::kUnconfigured) return;
  send_zero_torque();
  if (config_.disable_on_deactivate) {
    if (!bus_.send(piper::encode_enable(false))) ++counters_.tx_failed;
  }
  if (state_ == DeviceState::kActive) state_ = DeviceState::kInactive;
}

void PiperArm::estop() noexcept {
  if (!bus_.send(piper::encode_estop())) ++counters_.tx_failed;
  if (state_ != DeviceState::kUnconfigured) {
    state_ = DeviceState::kFault;
    fault_ = Fault{piper_fault::kEStop, "PiPER emergency stop sent"};
  }
}

bool PiperArm::clear_fault() noexcept {
  if (state_ != DeviceState::kFault) return state_ == DeviceState::kInactive;
  drain();
  const int64_t now = clock_.now_ns();
  const int64_t saved = activated_ns_;
  activated_ns_ = now - 1'000 * kNsPerMs;  // judge freshness without the activation grace
  const bool fresh = stale_stream(now, false) == nullptr;
  activated_ns_ = saved;
  const CanBusState bs = bus_.bus_state();
  if (!fresh || bs == CanBusState::kBusOff || bs == CanBusState::kDown ||
      image_.status.arm_status == 1) {
    return false;
  }
  state_ = DeviceState::kInactive;
  fault_ = {};
  return true;
}

}  // namespace openmaster::devices
