#include "devices/emulator_piper.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace openmaster::devices {

// ---------------------------------------------------------------------------------------------
// The emulated arm's own protocol tables, written from ../shared/reference/hardware-protocols.md
// (§1.3 mode byte, §1.4 MIT per-joint command, §1.6 torque ↔ current). Deliberately not taken
// from piper_protocol.hpp (make_mit_codec, decode_mit, uint_to_float, kTorqueConstantNmPerA): the
// driver encodes with those, and an emulator built from the same tables would cancel any wrong
// sign or scale in them.
namespace {

struct Version {
  int major = 0, minor = 0, build = 0;
  friend auto operator<=>(const Version&, const Version&) = default;
};

// §1.4 "Firmware bands for t_ff" (AGX firmware_reference.md), base PiPER. Physical joint torque
// = wire torque × b·c; the host sends wire = physical / (b·c).
//   firmware          frame               mode  t range   J1–3 b·c   J4–6 c
//   ≤ S-V1.8-2        8-bit t + CRC       0x04  ±8        4          0.813252
//   S-V1.8-3 … 1.8-7  8-bit t + CRC       0x04  ±8        1 (master applies b)  0.813252
//   ≥ S-V1.8-8        12-bit t, no CRC    0x06  ±16       1          0.813252
// (physical limits: J1–3 ±32 / ±8 / ±16 N·m, J4–6 ≈ ±6.51 / ±6.51 / ±13.0 N·m).
struct BandRow {
  Version last;  // the band covers firmware up to and including this version
  bool wide;
  uint8_t mode_byte;
  double wire_limit_nm;
  double j13_scale;
  double j46_scale;
};
constexpr std::array<BandRow, 3> kBands{{
    {{1, 8, 2}, false, 0x04, 8.0, 4.0, 0.813252},
    {{1, 8, 7}, false, 0x04, 8.0, 1.0, 0.813252},
    {{9999, 0, 0}, true, 0x06, 16.0, 1.0, 0.813252},
}};

// §1.4 "Sign": MIT position and torque act reversed on joints 1, 2, 4, 6 on firmware older than
// V1.7-3 (RR piper_control flip map [T,T,F,T,F,T]); on PiPER-X S-V1.8-8 on joints 4, 5 (fixed in
// S-V1.8-9). Velocity is the derivative of the reversed position, so it is reversed with it.
constexpr Version kFlipFixed{1, 7, 3};
constexpr std::array<bool, kArmJoints> kOldFirmwareReversed{true, true, false, true, false, true};
constexpr Version kPiperXQuirk{1, 8, 8};
constexpr std::array<bool, kArmJoints> kPiperXReversed{false, false, false, true, true, false};

// §1.4 field ranges (SDK __JointMitCtrl, "do not change") and widths.
constexpr double kPosRangeRad = 12.5;   // p_des ∈ [−12.5, 12.5] rad, 16 bit
constexpr double kVelRangeRadS = 45.0;  // v_des ∈ [−45, 45] rad/s, 12 bit
constexpr double kKpMax = 500.0;        // kp ∈ [0, 500], 12 bit
constexpr double kKdRange = 5.0;        // kd ∈ [−5, 5], 12 bit

// Linear decode over the field's span: code 0 → lo, code 2^bits − 1 → hi (§1.4: "assumed linear
// with the same span").
double field(uint32_t code, int bits, double lo, double hi) {
  const double top = static_cast<double>((uint32_t{1} << bits) - 1U);
  return lo + (hi - lo) * (static_cast<double>(code) / top);
}

// §1.6: drive current → joint torque. J1–3: SDK coefficient 1.18125 × 4 = 4.725 N·m/A (the ×4 of
// SDK Q&A §3.2 after PR #105); J4–6: 0.95844 N·m/A.
constexpr std::array<double, kArmJoints> kNmPerAmp{4.725, 4.725, 4.725, 0.95844, 0.95844, 0.95844};

// One decoded MIT frame in wire units (§1.4 layout, MSB first).
struct MitFields {
  uint32_t p = 0, v = 0, kp = 0, kd = 0, t = 0;
  bool crc_ok = true;
};
MitFields unpack_mit(const std::array<uint8_t, 8>& d, bool wide) {
  MitFields m;
  m.p = (uint32_t{d[0]} << 8) | d[1];                    // byte 0–1: p_des[15:0]
  m.v = (uint32_t{d[2]} << 4) | (uint32_t{d[3]} >> 4);   // byte 2, 3 high: v_des[11:0]
  m.kp = ((uint32_t{d[3]} & 0x0FU) << 8) | d[4];         // byte 3 low, 4: kp[11:0]
  m.kd = (uint32_t{d[5]} << 4) | (uint32_t{d[6]} >> 4);  // byte 5, 6 high: kd[11:0]
  if (wide) {
    m.t = ((uint32_t{d[6]} & 0x0FU) << 8) | d[7];  // byte 6 low, 7: t[11:0]
  } else {
    m.t = ((uint32_t{d[6]} & 0x0FU) << 4) | (uint32_t{d[7]} >> 4);  // byte 6 low, 7 high: t[7:0]
    uint8_t x = 0;
    for (std::size_t i = 0; i < 7; ++i) x ^= d[i];
    m.crc_ok = (x & 0x0FU) == (d[7] & 0x0FU);  // CRC = XOR of bytes 0–6, low nibble
  }
  return m;
}

}  // namespace

PiperEmulator::MitTables PiperEmulator::mit_tables(const std::string& firmware,
                                                   piper::Variant variant) {
  Version v;
  const std::size_t at = firmware.find("S-V");
  if (at == std::string::npos ||
      std::sscanf(firmware.c_str() + at, "S-V%d.%d-%d", &v.major, &v.minor, &v.build) != 3 ||
      v.major < 0 || v.minor < 0 || v.build < 0) {
    throw std::invalid_argument("PiPER emulator: firmware '" + firmware +
                                "' is not S-V<major>.<minor>-<build>");
  }
  MitTables t;
  const BandRow* row = &kBands.back();
  for (const BandRow& r : kBands) {
    if (v <= r.last) {
      row = &r;
      break;
    }
  }
  t.wide = row->wide;
  t.mode_byte = row->mode_byte;
  t.wire_limit_nm = row->wire_limit_nm;
  for (std::size_t j = 0; j < kArmJoints; ++j) {
    t.physical_per_wire[j] = j < 3 ? row->j13_scale : row->j46_scale;
  }
  if (v < kFlipFixed) {
    t.reversed = kOldFirmwareReversed;
  } else if (variant == piper::Variant::kPiperX && v == kPiperXQuirk) {
    t.reversed = kPiperXReversed;
  }
  return t;
}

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
  mit_ = mit_tables(config_.firmware, config_.variant);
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
      if (lost_queries_ > 0) {
        --lost_queries_;
        return;
      }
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
    } else if (f.id >= 0x15A && f.id <= 0x15F) {  // §1.2: MIT command J1 … J6
      const auto j = static_cast<std::size_t>(f.id - 0x15A);
      const MitFields w = unpack_mit(d, mit_.wide);
      if (!w.crc_ok) {
        ++counters_.crc_errors;
      } else if (!(ctrl_mode_ == 0x01 && move_mode_ == mit_.mode_byte && mit_flag_ == 0xAD) ||
                 !enabled_[j] || arm_status_ == 1) {
        ++counters_.mit_ignored;
      } else {
        ++counters_.mit_frames;
        const double s = mit_.reversed[j] ? -1.0 : 1.0;
        const double lim = mit_.wire_limit_nm;
        piper::MitJointCommand c;
        c.p_des_rad = s * field(w.p, 16, -kPosRangeRad, kPosRangeRad);
        c.v_des_rad_s = s * field(w.v, 12, -kVelRangeRadS, kVelRangeRadS);
        c.kp = field(w.kp, 12, 0.0, kKpMax);
        c.kd = field(w.kd, 12, -kKdRange, kKdRange);
        c.tau_ff_nm = s * field(w.t, mit_.wide ? 12 : 8, -lim, lim) * mit_.physical_per_wire[j];
        cmd_[j] = c;
        sync_plant();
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
      const double lim = mit_.wire_limit_nm * mit_.physical_per_wire[j];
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
    h.current_a = tau_[k] / kNmPerAmp[k];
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
void PiperEmulator::lose_firmware_queries(int n) {
  std::lock_guard lock(mutex_);
  lost_queries_ = std::max(0, n);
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
  return ctrl_mode_ == 0x01 && move_mode_ == mit_.mode_byte && mit_flag_ == 0xAD;
}
double PiperEmulator::torque_limit_nm(int joint) const {
  const auto j = static_cast<std::size_t>(std::clamp(joint, 0, kArmJoints - 1));
  return mit_.wire_limit_nm * mit_.physical_per_wire[j];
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
