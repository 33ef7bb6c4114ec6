#pragma once
// Simulated LK MF4005 on a VirtualCanBus: one drive ID, replies on 0x140 + id or 0x180 + id with
// the real MF scaling (33/4096 A/LSB, 1 dps/LSB, uint16 encoder, 0.01° multi-turn, status 1 in
// the V2.36 or V2.35 layout). One request → one reply, synchronously (the real drive answers
// within 0.25 ms). The drive-reported current is `reported_ratio` × commanded (0.631 on the
// console's units, paper); the rotor sees K_t × reported current. A first-order thermal model
// drives the temperature. Errors are injectable: the drive switches itself off, reports the bits
// in 0x9A/0x9B and clears them on 0x9B only when the cause is gone.

#include <memory>
#include <mutex>

#include "devices/can_virtual.hpp"
#include "devices/mf4005_protocol.hpp"

namespace openmaster::devices {

struct Mf4005EmulatorConfig {
  int motor_id = 2;
  int reply_id_base = 0x140;
  mf4005::StatusLayout status_layout = mf4005::StatusLayout::kV236;
  double reported_ratio = 0.631;  // drive-reported / commanded current
  double kt_nm_per_a = 0.0613;    // N·m/A (paper)
  double inertia_kgm2 = 6e-5;     // rotor + link, kg·m²
  double damping_nms = 3e-4;      // N·m·s/rad
  int encoder_bits = 16;
  double bus_voltage_v = 12.4;
  double ambient_c = 25.0;
  double winding_resistance_ohm = 4.0;
  double thermal_resistance_c_per_w = 6.0;
  double thermal_time_constant_s = 200.0;
  double angle0_rad = 0.25;
};

struct Mf4005EmulatorCounters {
  uint64_t commands = 0;
  uint64_t torque_commands = 0;
  uint64_t motor_off = 0;
  uint64_t motor_on = 0;
  uint64_t clear_requests = 0;
};

class Mf4005Emulator final : public CanListener {
 public:
  Mf4005Emulator(Mf4005EmulatorConfig config, VirtualCanBus& bus, int64_t start_ns = 0);
  ~Mf4005Emulator() override;

  void step(int64_t now_ns);
  void on_frame(const CanFrame& frame) noexcept override;

  // Fault injection: error bits appear, the drive turns off; `persistent` = cause still present.
  void inject_error(uint8_t bits, bool persistent = true);
  void remove_error_cause();
  void set_silent(bool silent);  // stop answering (unplugged)
  void set_external_torque(double tau_nm);

  [[nodiscard]] bool motor_on() const;
  [[nodiscard]] double commanded_current_a() const;
  [[nodiscard]] double angle_rad() const;
  [[nodiscard]] double temperature_c() const;
  [[nodiscard]] uint8_t error_bits() const;
  [[nodiscard]] Mf4005EmulatorCounters counters() const;

 private:
  CanFrame common_reply(uint8_t cmd) const;

  Mf4005EmulatorConfig config_;
  std::unique_ptr<VirtualCanEndpoint> endpoint_;
  mutable std::mutex mutex_;
  int64_t now_ns_;
  bool on_ = false;
  bool silent_ = false;
  double iq_cmd_a_ = 0.0;
  double angle_ = 0.0, speed_ = 0.0;    // rad, rad/s (physical)
  double multi_turn_offset_rad_ = 0.0;  // 0x80 clears the multi-turn count
  double temperature_c_ = 25.0;
  double tau_ext_ = 0.0;
  uint8_t errors_ = 0;
  bool cause_present_ = false;
  Mf4005EmulatorCounters counters_{};
};

}  // namespace openmaster::devices
