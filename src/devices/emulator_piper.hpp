#pragma once
// Simulated PiPER on a VirtualCanBus: answers the real frames with the real bytes.
//  - 0x4AF query → ASCII firmware frames ("… S-V1.8-8 …"), version from the config
//  - 0x471 enable/disable (drives report it in low-speed bit 6; the emulator sends one
//    low-speed set right away so enabling is confirmed without waiting for the 40 Hz slot)
//  - 0x151 mode: MIT frames act only in CAN control + the MIT move mode of *its* firmware
//    (0x04 or 0x06) + flag 0xAD; 0x150 e-stop/resume; 0x47A/0x477→0x47B collision levels
//  - 0x15A–0x15F MIT frames decoded with its own firmware's encoding (CRC checked on 8-bit
//    frames, torque divisors and sign quirks inverted) → a per-joint plant
//    I·q̈ = τ + τ_ext − b·q̇, τ = kp(p−q) + kd(v−q̇) + τ_ff clamped to the band limit
//  - feedback at the real rates: 0x2A1, 0x2A5–0x2A7, 0x251–0x256 at 200 Hz, 0x261–0x266 at 40 Hz
// Independent oracle: the MIT decoding (bit layout, field ranges, firmware bands, torque
// scale, sign quirks, mode byte) and the feedback current scale are the emulator's own tables,
// written from hardware-protocols.md §1.3, §1.4 and §1.6 (emulator_piper.cpp), not the driver's
// piper::make_mit_codec / decode_mit / kTorqueConstantNmPerA: a wrong sign or scale in the
// driver's tables makes the emulated arm produce the wrong physical torque instead of cancelling
// (tests/devices/piper_oracle_test.cpp).
// Commands are handled synchronously in the sender's thread (CanListener); step(now) advances
// the plant and emits the due feedback. Thread-safe. Faults are injectable.

#include <array>
#include <memory>
#include <mutex>
#include <string>

#include "devices/can_virtual.hpp"
#include "devices/leader_arm.hpp"
#include "devices/piper_protocol.hpp"

namespace openmaster::devices {

struct PiperEmulatorConfig {
  std::string firmware = "S-V1.8-8";
  piper::Variant variant = piper::Variant::kPiper;
  ArmVector inertia_kgm2{0.08, 0.12, 0.05, 0.005, 0.004, 0.002};  // per joint, kg·m²
  ArmVector damping_nms{0.4, 0.4, 0.3, 0.05, 0.05, 0.03};         // viscous, N·m·s/rad
  ArmVector q0_rad{0.0, 0.8, -0.9, 0.0, 0.3, 0.0};                // initial joint angles, rad
  double feedback_rate_hz = 200.0;  // 0x2A1, 0x2A5–0x2A7, 0x251–0x256
  double low_speed_rate_hz = 40.0;  // 0x261–0x266
  double bus_voltage_v = 24.0;
  double motor_temperature_c = 32.0;
  int64_t substep_ns = 500'000;  // plant integration step
};

// External plant behind the emulated drives (called with the emulator's lock held; the plant
// must not call back into the emulator).
class PiperPlant {
 public:
  virtual ~PiperPlant() = default;
  // Drive state after every accepted command / enable / e-stop change: the decoded per-joint MIT
  // commands (physical units, this firmware's quirks undone), which drives are enabled, e-stop.
  virtual void apply(const std::array<piper::MitJointCommand, kArmJoints>& command,
                     const std::array<bool, kArmJoints>& enabled, bool estop) noexcept = 0;
  // Joint state for the feedback frames: angles (rad), velocities (rad/s) and the torque the
  // drives report producing (N·m, sent as current = τ / K_t).
  virtual void state(ArmVector& q_rad, ArmVector& qd_rad_s, ArmVector& tau_nm) const noexcept = 0;
};

struct PiperEmulatorCounters {
  uint64_t mit_frames = 0;   // accepted MIT frames
  uint64_t mit_ignored = 0;  // MIT frames while not enabled / not in MIT mode / e-stopped
  uint64_t crc_errors = 0;   // 8-bit frames with a bad CRC (dropped)
  uint64_t mode_frames = 0;
  uint64_t feedback_frames = 0;
  uint64_t firmware_queries = 0;
};

class PiperEmulator final : public CanListener {
 public:
  PiperEmulator(PiperEmulatorConfig config, VirtualCanBus& bus, int64_t start_ns = 0);
  ~PiperEmulator() override;

  // Advances the plant to now_ns and sends the feedback frames that fell due.
  void step(int64_t now_ns);
  void on_frame(const CanFrame& frame) noexcept override;

  // Setup: routes the drive state to `plant` and takes feedback from it (nullptr: own plant).
  void set_plant(PiperPlant* plant);

  // Fault injection.
  void set_silent(bool silent);                         // stop all feedback frames
  void lose_firmware_queries(int n);                    // the next n 0x4AF queries unanswered
  void set_low_speed_status(int joint, uint8_t extra);  // OR-ed into low-speed status bits
  void set_arm_status(uint8_t code);                    // 0x2A1 byte 1
  void set_external_torque(const ArmVector& tau_nm);    // operator's hand on the arm
  void send_raw(const CanFrame& frame);                 // any frame from the arm's endpoint

  // Observation.
  [[nodiscard]] ArmVector q() const;
  [[nodiscard]] ArmVector qd() const;
  [[nodiscard]] ArmVector applied_torque_nm() const;    // τ the joints produce (physical)
  [[nodiscard]] ArmVector commanded_tau_ff_nm() const;  // decoded τ_ff (physical)
  [[nodiscard]] bool enabled(int joint) const;
  [[nodiscard]] bool mit_active() const;
  [[nodiscard]] bool estopped() const;
  [[nodiscard]] std::array<uint8_t, kArmJoints> collision_level() const;
  [[nodiscard]] PiperEmulatorCounters counters() const;
  // Largest physical torque a MIT frame of this firmware carries on joint 0…5, N·m (§1.4).
  [[nodiscard]] double torque_limit_nm(int joint) const;
  // The move-mode byte this firmware accepts MIT frames in (0x04, or 0x06 from S-V1.8-8).
  [[nodiscard]] uint8_t mit_mode_byte() const { return mit_.mode_byte; }

  // The emulated firmware's MIT encoding (from hardware-protocols.md §1.4, not the driver's).
  struct MitTables {
    bool wide = true;             // 12-bit torque, no CRC (≥ S-V1.8-8); false: 8-bit + CRC
    uint8_t mode_byte = 0x06;     // 0x151 byte 1 for MIT
    double wire_limit_nm = 16.0;  // t field range ±wire_limit_nm (wire N·m)
    std::array<double, kArmJoints> physical_per_wire{};  // physical τ = wire τ × this
    std::array<bool, kArmJoints> reversed{};  // MIT position/velocity/torque act reversed
  };
  // The tables of a firmware string "S-V<major>.<minor>-<build>"; throws std::invalid_argument.
  static MitTables mit_tables(const std::string& firmware, piper::Variant variant);
  [[nodiscard]] const MitTables& mit_tables() const { return mit_; }

 private:
  struct Outbox;
  void integrate(int64_t dt_ns);
  void emit_feedback(Outbox& out);
  void emit_low_speed(Outbox& out);
  void flush(Outbox& out);
  void sync_plant();  // mutex_ held

  PiperEmulatorConfig config_;
  std::unique_ptr<VirtualCanEndpoint> endpoint_;
  MitTables mit_{};
  mutable std::mutex mutex_;
  int64_t now_ns_;
  int64_t next_feedback_ns_;
  int64_t next_low_ns_;
  ArmVector q_{}, qd_{}, tau_{}, tau_ext_{};
  std::array<piper::MitJointCommand, kArmJoints> cmd_{};
  std::array<bool, kArmJoints> enabled_{};
  std::array<uint8_t, kArmJoints> extra_status_{};
  std::array<uint8_t, kArmJoints> collision_{};
  uint8_t ctrl_mode_ = 0, move_mode_ = 0, mit_flag_ = 0;
  uint8_t arm_status_ = 0;
  bool silent_ = false;
  int lost_queries_ = 0;  // firmware queries still to leave unanswered
  PiperPlant* plant_ = nullptr;
  PiperEmulatorCounters counters_{};
};

}  // namespace openmaster::devices
