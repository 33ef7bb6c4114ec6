#pragma once
// One LK MF4005 wrist axis on a CAN bus (implements WristMotor). Two axes per hand share one
// physical bus: give each Mf4005Motor its own CanBus endpoint/socket (it filters on its reply ID).
//
// configure(): reads status 1 (0x9A: presence, errors) listening on both reply IDs, and refuses a
//   drive that answers on the other generation's ID than reply_id_base names (or a status_layout
//   of the other generation); then the multi-turn angle (0x92) and the encoder (0x9C); throws
//   with context when the unit does not answer or reports errors.
// activate(): motor on (0x88, echo awaited).
// write_current() (RT): one 0xA1 torque frame with iq = clamp(sign·i, ±current_limit_a) rounded
//   to 33/4096 A; every status_every_n_writes calls also a 0x9A status request.
// read() (RT): drains replies. Multi-turn angle = 0x92 angle at configure + unwrapped encoder
//   motion since then (encoder_bits per turn). Current = drive-reported iq (on the console's
//   MF4005 ≈ 0.631 × commanded, see reference §3.6), sign applied.
// Faults: non-zero error bits in a status reply → motor off (0x80) and Fault(0x100 | bits);
//   no reply for watchdog_ms while active → motor off and Fault(kNoReply); bus down → Fault. The
//   reply's age is running time of the host (host_absence.hpp): a stall of the host itself,
//   which paused the requests too, is ridden through; a silent drive trips as before.
// `sign` (±1) flips command and feedback together; with +1 the interface's "motor sign" is the
// drive's own direction.

#include <string>

#include "core/clock.hpp"
#include "core/units.hpp"
#include "devices/can_bus.hpp"
#include "devices/host_absence.hpp"
#include "devices/mf4005_protocol.hpp"
#include "devices/wrist_motor.hpp"

namespace openmaster::devices {

struct Mf4005Config {
  std::string name = "wrist";
  int motor_id = 2;           // LK ID 1…32 (command ID 0x140 + id)
  int reply_id_base = 0x140;  // 0x140 (V2.35, console units) or 0x180 (V2.36)
  // Status-1 layout: auto (default) follows reply_id_base's generation (0x140 → v235, 0x180 →
  // v236); an explicit layout of the other generation is refused at configure().
  mf4005::StatusLayout status_layout = mf4005::StatusLayout::kAuto;
  double sign = 1.0;               // +1 or −1 (axis direction)
  double current_limit_a = 1.5;    // host clamp of the iq command, A (paper: 1.5 A per axis)
  int watchdog_ms = 20;            // max time without a reply while active, ms
  int host_gap_ms = 10;            // a gap between two read() calls beyond this is host absence
  int encoder_bits = 16;           // encoder counts per turn = 2^encoder_bits
  int status_every_n_writes = 20;  // 0x9A request period in write() calls (10 Hz at 200 Hz)
  int reply_timeout_ms = 50;       // setup requests, ms
  template <class V>
  void visit(V& v) {
    v("name", name);
    v("motor_id", motor_id);
    v("reply_id_base", reply_id_base);
    v.choice("status_layout", status_layout,
             {{"auto", mf4005::StatusLayout::kAuto},
              {"v236", mf4005::StatusLayout::kV236},
              {"v235", mf4005::StatusLayout::kV235}});
    v("sign", sign);
    v("current_limit_a", current_limit_a);
    v("watchdog_ms", watchdog_ms);
    v("host_gap_ms", host_gap_ms);
    v("encoder_bits", encoder_bits);
    v("status_every_n_writes", status_every_n_writes);
    v("reply_timeout_ms", reply_timeout_ms);
  }
};

namespace mf4005_fault {
inline constexpr uint32_t kNoReply = 1;
inline constexpr uint32_t kBus = 2;
inline constexpr uint32_t kDriveErrorBase = 0x100;  // | error bits
}  // namespace mf4005_fault

struct Mf4005Counters {
  uint64_t replies = 0;
  uint64_t malformed = 0;  // frames on our reply ID that did not decode: dropped
  uint64_t foreign = 0;    // frames with other IDs (ignored)
  uint64_t tx_failed = 0;
  uint64_t clamped = 0;
  uint64_t writes = 0;
};

class Mf4005Motor final : public WristMotor {
 public:
  Mf4005Motor(Mf4005Config config, CanBus& bus, const core::Clock& clock);

  const char* name() const noexcept override { return config_.name.c_str(); }
  void configure() override;
  void activate() override;
  void deactivate() noexcept override;
  // Motor off (0x80; the e-stop): the drive disables itself and clears its multi-turn count and
  // last command, so the next start configures it again. RT-safe.
  void motor_off() noexcept;
  [[nodiscard]] DeviceState state() const noexcept override { return state_; }
  [[nodiscard]] Fault fault() const noexcept override { return fault_; }
  bool clear_fault() noexcept override;
  [[nodiscard]] bool read(WristFeedback& out) noexcept override;
  [[nodiscard]] bool write_current(double current_a) noexcept override;

  // Diagnostics, not RT (blocks up to reply_timeout_ms): one status-1 request (0x9A); false
  // without a reply. Does not move the motor.
  bool request_status(mf4005::Reply& out) { return request(mf4005::kCmdReadStatus1, out); }
  [[nodiscard]] const WristFeedback& last_feedback() const { return feedback_; }
  [[nodiscard]] const Mf4005Config& config() const { return config_; }
  [[nodiscard]] const Mf4005Counters& counters() const { return counters_; }
  [[nodiscard]] double bus_voltage_v() const { return bus_voltage_v_; }
  [[nodiscard]] uint32_t reply_id() const {
    return static_cast<uint32_t>(config_.reply_id_base + config_.motor_id);
  }

 private:
  void handle(const CanFrame& f) noexcept;
  void drain() noexcept;
  bool request(uint8_t cmd, mf4005::Reply& reply);
  void enter_fault(uint32_t code, const char* what) noexcept;
  [[nodiscard]] uint8_t id() const { return static_cast<uint8_t>(config_.motor_id); }

  Mf4005Config config_;
  CanBus& bus_;
  const core::Clock& clock_;
  DeviceState state_ = DeviceState::kUnconfigured;
  Fault fault_{};
  Mf4005Counters counters_{};
  WristFeedback feedback_{};
  bool has_feedback_ = false;
  double counts_per_turn_ = 65536.0;
  mf4005::StatusLayout layout_ = mf4005::StatusLayout::kV235;  // resolved at configure()
  double angle0_rad_ = 0.0;  // drive multi-turn angle at configure (drive sign)
  core::AngleUnwrapper unwrap_{65536.0};
  double encoder0_ = 0.0;
  bool have_encoder0_ = false;
  double bus_voltage_v_ = 0.0;
  int64_t last_reply_ns_ = 0;
  WatchedStream reply_{};
  HostAbsence absence_{};
  int writes_since_status_ = 0;
  mf4005::Reply last_{};
};

}  // namespace openmaster::devices
