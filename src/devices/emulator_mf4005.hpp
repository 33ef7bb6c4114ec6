#pragma once
// Simulated LK MF4005 on a VirtualCanBus: one drive ID, replies on 0x140 + id or 0x180 + id with
// the real MF scaling (33/4096 A/LSB, 1 dps/LSB, uint16 encoder, 0.01° multi-turn, status 1 in
// the V2.36 or V2.35 layout). One request → one reply, synchronously (the real drive answers
// within 0.25 ms). The drive-reported current is `reported_ratio` × commanded (0.631 on the
// console's units, paper); the rotor sees K_t × reported current. A first-order thermal model
// drives the temperature. Errors are injectable: the drive switches itself off, reports the bits
// in 0x9A/0x9B and clears them on 0x9B only when the cause is gone.
//
// Plant hook: with set_plant(), the commanded iq goes to an Mf4005Plant (e.g. a MuJoCo rig's
// motor model) and the replies report the plant's angle, speed, delivered current and
// temperature; the emulator's own rotor/thermal model is then not integrated.

#include <memory>
#include <mutex>

#include "devices/can_virtual.hpp"
#include "devices/mf4005_protocol.hpp"

namespace openmaster::devices {

struct Mf4005EmulatorConfig {
  int motor_id = 2;
  int reply_id_base = 0x140;
  // The layout of its status replies; auto: that of reply_id_base's generation (as a real drive).
  mf4005::StatusLayout status_layout = mf4005::StatusLayout::kAuto;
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

// External plant behind an emulated drive, in the drive's own direction (called with the
// emulator's lock held; must not call back into the emulator).
struct Mf4005PlantState {
  double angle_rad = 0.0;       // multi-turn shaft angle, rad
  double speed_rad_s = 0.0;     // rad/s
  double current_a = 0.0;       // current the drive reports (delivered), A
  double temperature_c = 25.0;  // °C
};
class Mf4005Plant {
 public:
  virtual ~Mf4005Plant() = default;
  // Commanded iq (A, already clamped to the drive's ±2048 LSB range); 0 when the motor is off.
  virtual void command(double iq_a) noexcept = 0;
  [[nodiscard]] virtual Mf4005PlantState state() const noexcept = 0;
};

struct Mf4005EmulatorCounters {
  uint64_t commands = 0;
  uint64_t torque_commands = 0;
  uint64_t motor_off = 0;
  uint64_t motor_on = 0;
  uint64_t clear_requests = 0;
  uint64_t replies = 0;  // reply frames sent
};

class Mf4005Emulator final : public CanListener {
 public:
  Mf4005Emulator(Mf4005EmulatorConfig config, VirtualCanBus& bus, int64_t start_ns = 0);
  ~Mf4005Emulator() override;

  void step(int64_t now_ns);
  void on_frame(const CanFrame& frame) noexcept override;
  // Setup: routes the command to `plant` and takes the reported state from it (nullptr: own).
  void set_plant(Mf4005Plant* plant);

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
  void set_iq(double iq_a);  // mutex_ held
  void pull_plant();         // mutex_ held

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
  Mf4005Plant* plant_ = nullptr;
  double plant_current_a_ = 0.0;
  Mf4005EmulatorCounters counters_{};
};

}  // namespace openmaster::devices
