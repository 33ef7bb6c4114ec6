#include "devices/emulator_piper.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace openmaster::devices {

struct PiperEmulator::Outbox {
  std::array<CanFrame, 48> frames{};
  std::size_t n = 0;
  void add(const CanFrame& f) {
    if (n < frames.size()) frames[n++] = f;
  }
};

PiperEmulator::PiperEmulator(PiperEmulatorConfig config, VirtualCanBus& bus, int64_t start_ns)
    : config_(std::move(config)),
      now_ns_(start_ns),
      next_feedback_ns_(start_ns),
      next_low_ns_(start_ns) {
  const auto v = piper::parse_firmware_version(config_.firmware);
  if (!v) {
    throw std::invalid_argument("PiPER emulator: firmware '" + config_.firmware +
                                "' is not S-V<major>.<minor>-<build>");
  }
  version_ = *v;
  codec_ = piper::make_mit_codec(version_, config_.variant, true);
  q_ = config_.q0_rad;
  endpoint_ = bus.open("piper-emulator");
  const std::array<CanFilter, 5> filters{{{0x150, 0x7F0, false},
                                          {0x470, 0x7F0, false},
                                          {piper::kIdFirmware, 0x7FF, false},
                                          {0x121, 0x7FF, false},
                                          {0x191, 0x7FF, false}}};
  endpoint_->set_filters(filters);
  endpoint_->set_listener(this);
}

PiperEmulator::~PiperEmulator() { endpoint_->set_listener(nullptr); }

void PiperEmulator::flush(Outbox& out) {
  for (std::size_t i = 0; i < out.n; ++i) {
    if (endpoint_->send(out.frames[i])) {
      std::lock_guard lock(mutex_);
      ++counters_.feedback_frames;
    }
  }
  out.n = 0;
}

void PiperEmulator::on_frame(const CanFrame& f) noexcept {
  Outbox out;
  {
    std::lock_guard lock(mutex_);
    if (!f.is_standard_data(8)) return;
    const auto& d = f.data;
    if (f.id == piper::kIdFirmware && d[0] == 0x01) {
      ++counters_.firmware_queries;
      char text[40];
      std::memset(text, 0, sizeof(text));
      const std::string s = "PiPER-EMU " + config_.firmware + " ";
      std::memcpy(text, s.data(), std::min(s.size(), sizeof(text) - 1));
      const std::size_t len = std::min(s.size(), sizeof(text) - 1);
      for (std::size_t at = 0; at < len; at += 8) {
        std::array<uint8_t, 8> b{};
        for (std::size_t k = 0; k < 8; ++k) b[k] = static_cast<uint8_t>(text[at + k]);
        out.add(make_frame(piper::kIdFirmware, b));
      }
    } else if (f.id == piper::kIdMotorEnable) {
      const bool en = d[1] == 0x02;
      if (d[0] == 7 || d[0] == 0xFF) {
        enabled_.fill(en);
      } else if (d[0] >= 1 && d[0] <= 6) {
        enabled_[d[0] - 1U] = en;
      }
      if (!en) cmd_ = {};
      sync_plant();
      if (!silent_) emit_low_speed(out);
    } else if (f.id == piper::kIdMotionCtrl2) {
      ++counters_.mode_frames;
      ctrl_mode_ = d[0];
      move_mode_ = d[1];
      mit_flag_ = d[3];
    } else if (f.id == piper::kIdMotionCtrl1) {
      if (d[0] == 0x01) {
        arm_status_ = 1;
        cmd_ = {};
      } else if (d[0] == 0x02) {  // reset: power off, clear errors
        arm_status_ = 0;
        enabled_.fill(false);
        cmd_ = {};
      }
      sync_plant();
    } else if (f.id == piper::kIdCollisionSet) {
      for (std::size_t j = 0; j < kArmJoints; ++j) collision_[j] = std::min<uint8_t>(d[j], 8);
    } else if (f.id == piper::kIdParamQuery && d[0] == 0x02) {
      std::array<uint8_t, 8> b{};
      for (std::size_t j = 0; j < kArmJoints; ++j) b[j] = collision_[j];
      out.add(make_frame(piper::kIdCollisionReport, b));
    } else {
      int joint = 0;
      piper::MitWire w;
      if (piper::decode_mit(f, codec_.band, joint, w)) {
        const auto j = static_cast<std::size_t>(joint);
        if (!w.crc_ok) {
          ++counters_.crc_errors;
        } else if (!(ctrl_mode_ == 0x01 && move_mode_ == codec_.mode_byte() && mit_flag_ == 0xAD) ||
                   !enabled_[j] || arm_status_ == 1) {
          ++counters_.mit_ignored;
        } else {
          ++counters_.mit_frames;
          const double s = codec_.flip[j] ? -1.0 : 1.0;
          piper::MitJointCommand c;
          c.p_des_rad = s * piper::uint_to_float(w.p, piper::kPMin, piper::kPMax, 16);
          c.v_des_rad_s = s * piper::uint_to_float(w.v, piper::kVMin, piper::kVMax, 12);
          c.kp = piper::uint_to_float(w.kp, piper::kKpMin, piper::kKpMax, 12);
          c.kd = piper::uint_to_float(w.kd, piper::kKdMin, piper::kKdMax, 12);
          c.tau_ff_nm = s * piper::mit_wire_torque(w.t, codec_.band) * codec_.torque_divisor[j];
          cmd_[j] = c;
          sync_plant();
        }
      }
    }
  }
  flush(out);
}

void PiperEmulator::sync_plant() {
  if (plant_ != nullptr) plant_->apply(cmd_, enabled_, arm_status_ == 1);
}

void PiperEmulator::set_plant(PiperPlant* plant) {
  std::lock_guard lock(mutex_);
  plant_ = plant;
  sync_plant();
  if (plant_ != nullptr) plant_->state(q_, qd_, tau_);
}

void PiperEmulator::integrate(int64_t dt_ns) {
  if (plant_ != nullptr) return;  // the external plant advances itself
  const double dt = static_cast<double>(dt_ns) * 1e-9;
  for (std::size_t j = 0; j < kArmJoints; ++j) {
    double tau = 0.0;
    if (arm_status_ == 1) {
      tau = -2.0 * qd_[j];  // e-stop: brake to a slow stop
    } else if (enabled_[j]) {
      const piper::MitJointCommand& c = cmd_[j];
      tau = c.kp * (c.p_des_rad - q_[j]) + c.kd * (c.v_des_rad_s - qd_[j]) + c.tau_ff_nm;
      const double lim = codec_.physical_limit_nm(static_cast<int>(j));
      tau = std::clamp(tau, -lim, lim);
    }
    tau_[j] = tau;
    const double qdd =
        (tau + tau_ext_[j] - config_.damping_nms[j] * qd_[j]) / config_.inertia_kgm2[j];
    qd_[j] += qdd * dt;
    q_[j] += qd_[j] * dt;
  }
}

void PiperEmulator::emit_low_speed(Outbox& out) {
  if (plant_ != nullptr) plant_->state(q_, qd_, tau_);
  for (int j = 0; j < kArmJoints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    piper::LowSpeedFrame l;
    l.bus_voltage_v = config_.bus_voltage_v;
    l.driver_temperature_c = config_.motor_temperature_c - 2.0;
    l.motor_temperature_c = config_.motor_temperature_c;
    l.status = static_cast<uint8_t>((enabled_[k] ? piper::low_speed_bits::kEnabled : 0) |
                                    extra_status_[k]);
    l.bus_current_a = j < 3 ? std::abs(tau_[k]) * 0.05 : 0.0;
    out.add(piper::encode_low_speed(j, l));
  }
}

void PiperEmulator::emit_feedback(Outbox& out) {
  if (plant_ != nullptr) plant_->state(q_, qd_, tau_);
  piper::ArmStatusFrame s;
  s.ctrl_mode = ctrl_mode_;
  s.arm_status = arm_status_;
  s.mode_feedback = move_mode_;
  out.add(piper::encode_arm_status(s));
  for (int p = 0; p < 3; ++p) {
    out.add(piper::encode_joint_angles(p, q_[static_cast<std::size_t>(2 * p)],
                                       q_[static_cast<std::size_t>(2 * p + 1)]));
  }
  for (int j = 0; j < kArmJoints; ++j) {
    const auto k = static_cast<std::size_t>(j);
    piper::HighSpeedFrame h;
    h.speed_rad_s = qd_[k];
    h.current_a = tau_[k] / piper::kTorqueConstantNmPerA[k];
    h.position_rad = q_[k];
    out.add(piper::encode_high_speed(j, h));
  }
}

void PiperEmulator::step(int64_t now_ns) {
  const auto fb_period = static_cast<int64_t>(1e9 / config_.feedback_rate_hz);
  const auto low_period = static_cast<int64_t>(1e9 / config_.low_speed_rate_hz);
  for (;;) {
    Outbox out;
    bool done = false;
    {
      std::lock_guard lock(mutex_);
      // integrate up to the next event (feedback slot or now), in substeps
      const int64_t target = std::min({now_ns, next_feedback_ns_, next_low_ns_});
      while (now_ns_ < target) {
        const int64_t dt = std::min(config_.substep_ns, target - now_ns_);
        integrate(dt);
        now_ns_ += dt;
      }
      if (next_feedback_ns_ <= now_ns_) {
        if (!silent_) emit_feedback(out);
        next_feedback_ns_ += fb_period;
      }
      if (next_low_ns_ <= now_ns_) {
        if (!silent_) emit_low_speed(out);
        next_low_ns_ += low_period;
      }
      done = now_ns_ >= now_ns && next_feedback_ns_ > now_ns && next_low_ns_ > now_ns;
    }
    flush(out);
    if (done) break;
  }
}

void PiperEmulator::set_silent(bool silent) {
  std::lock_guard lock(mutex_);
  silent_ = silent;
}
void PiperEmulator::set_low_speed_status(int joint, uint8_t extra) {
  std::lock_guard lock(mutex_);
  extra_status_[static_cast<std::size_t>(std::clamp(joint, 0, 5))] = extra;
}
void PiperEmulator::set_arm_status(uint8_t code) {
  std::lock_guard lock(mutex_);
  arm_status_ = code;
}
void PiperEmulator::set_external_torque(const ArmVector& tau_nm) {
  std::lock_guard lock(mutex_);
  tau_ext_ = tau_nm;
}
void PiperEmulator::send_raw(const CanFrame& frame) { (void)endpoint_->send(frame); }

ArmVector PiperEmulator::q() const {
  std::lock_guard lock(mutex_);
  return q_;
}
ArmVector PiperEmulator::qd() const {
  std::lock_guard lock(mutex_);
  return qd_;
}
ArmVector PiperEmulator::applied_torque_nm() const {
  std::lock_guard lock(mutex_);
  return tau_;
}
ArmVector PiperEmulator::commanded_tau_ff_nm() const {
  std::lock_guard lock(mutex_);
  ArmVector t{};
  for (std::size_t j = 0; j < kArmJoints; ++j) t[j] = cmd_[j].tau_ff_nm;
  return t;
}
bool PiperEmulator::enabled(int joint) const {
  std::lock_guard lock(mutex_);
  return enabled_[static_cast<std::size_t>(std::clamp(joint, 0, 5))];
}
bool PiperEmulator::mit_active() const {
  std::lock_guard lock(mutex_);
  return ctrl_mode_ == 0x01 && move_mode_ == codec_.mode_byte() && mit_flag_ == 0xAD;
}
bool PiperEmulator::estopped() const {
  std::lock_guard lock(mutex_);
  return arm_status_ == 1;
}
std::array<uint8_t, kArmJoints> PiperEmulator::collision_level() const {
  std::lock_guard lock(mutex_);
  return collision_;
}
PiperEmulatorCounters PiperEmulator::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

}  // namespace openmaster::devices
