#pragma once
// PiPER arm driver on one CAN bus (implements LeaderArm). Speaks the real protocol
// (piper_protocol.hpp): reads the firmware version at configure() and picks the matching MIT
// encoding (band, torque divisors, sign quirks); enables the drives and enters per-joint MIT mode
// at activate(); streams one MIT frame per joint (plus the 0x151 mode frame) per write().
//
// Threading/RT: configure()/activate()/set_collision_level() are setup (block with timeouts,
// throw with context). read()/write()/deactivate()/estop() are RT-safe: no allocation, no
// blocking; they use only the bus's non-blocking send/receive. One thread drives the instance.
//
// Watchdog: every feedback frame (0x2A1, 0x2A5–0x2A7, 0x251–0x256, 0x261–0x266) has its own age
// limit; when any is exceeded while active, the driver sends zero-torque MIT frames and goes to
// Fault (kFeedbackTimeout). Ages are running time of the host (host_absence.hpp): the excess
// of a gap between two reads over host_gap_ms is not counted, so a stall of the host itself is
// ridden through and a silent arm still trips within its limit of running time. Host-side torque
// clamp: min(configured limit, what the frame of this firmware can carry), per joint.

#include <array>
#include <string>

#include "core/clock.hpp"
#include "devices/can_bus.hpp"
#include "devices/host_absence.hpp"
#include "devices/leader_arm.hpp"
#include "devices/piper_protocol.hpp"

namespace openmaster::devices {

struct PiperConfig {
  std::string name = "piper";
  // Firmware string to assume instead of querying 0x4AF (e.g. "S-V1.8-8"); empty = query.
  std::string firmware_override;
  int firmware_timeout_ms = 500;  // ms to wait for the 0x4AF reply
  piper::Variant variant = piper::Variant::kPiper;
  bool round_to_nearest = true;  // MIT quantisation; false = truncation like the vendor SDK
  std::array<double, kArmJoints> torque_limit_nm{8.0, 8.0, 8.0, 6.0, 6.0, 6.0};  // host clamp, N·m
  int feedback_timeout_ms = 25;    // 0x2A5–0x2A7 and 0x251–0x256 (200 Hz nominal), ms
  int status_timeout_ms = 50;      // 0x2A1 (200 Hz nominal), ms
  int low_speed_timeout_ms = 250;  // 0x261–0x266 (~40 Hz, inferred), ms
  int enable_timeout_ms = 1000;    // activate(): wait for all six "driver enabled" bits, ms
  int host_gap_ms = 10;            // a gap between two read() calls beyond this is host absence, ms
  bool send_mode_every_cycle = true;  // 0x151 before every MIT set (vendor demo practice)
  int install_position = 0;           // 0x151 byte 5: 0 leave, 1 upright, 2 left, 3 right
  // Collision-protection level per joint (0 off, 1–8), applied and read back at activate()
  // when set_collision_level is true; otherwise the arm keeps its own setting.
  bool set_collision_level = false;
  std::array<int, kArmJoints> collision_level{0, 0, 0, 0, 0, 0};
  bool disable_on_deactivate = false;  // true: 0x471 disable after the zero-torque frames
                                       // (the arm falls; only for a supported arm)
  template <class V>
  void visit(V& v) {
    v("name", name);
    v("firmware_override", firmware_override);
    v("firmware_timeout_ms", firmware_timeout_ms);
    v.choice("variant", variant,
             {{"piper", piper::Variant::kPiper}, {"piper_x", piper::Variant::kPiperX}});
    v("round_to_nearest", round_to_nearest);
    v("torque_limit_nm", torque_limit_nm);
    v("feedback_timeout_ms", feedback_timeout_ms);
    v("status_timeout_ms", status_timeout_ms);
    v("low_speed_timeout_ms", low_speed_timeout_ms);
    v("enable_timeout_ms", enable_timeout_ms);
    v("host_gap_ms", host_gap_ms);
    v("send_mode_every_cycle", send_mode_every_cycle);
    v("install_position", install_position);
    v("set_collision_level", set_collision_level);
    v("collision_level", collision_level);
    v("disable_on_deactivate", disable_on_deactivate);
  }
};

namespace piper_fault {
inline constexpr uint32_t kFeedbackTimeout = 1;  // a feedback frame went silent
inline constexpr uint32_t kEStop = 2;            // estop() was sent or the arm reports e-stop
inline constexpr uint32_t kBus = 3;              // bus off / down
}  // namespace piper_fault

struct PiperCounters {
  uint64_t frames = 0;     // feedback frames decoded
  uint64_t malformed = 0;  // known ID, wrong DLC/flags: dropped
  uint64_t unknown = 0;    // IDs this driver does not use
  uint64_t error_frames = 0;
  uint64_t tx_failed = 0;  // send() refused
  uint64_t cycles = 0;     // write() calls that sent a full set
  uint64_t clamped = 0;    // joint torques clamped by the host limit
};

class PiperArm final : public LeaderArm {
 public:
  PiperArm(PiperConfig config, CanBus& bus, const core::Clock& clock);

  const char* name() const noexcept override { return config_.name.c_str(); }
  void configure() override;
  void activate() override;
  void deactivate() noexcept override;
  [[nodiscard]] DeviceState state() const noexcept override { return state_; }
  [[nodiscard]] Fault fault() const noexcept override { return fault_; }
  bool clear_fault() noexcept override;
  [[nodiscard]] bool read(ArmFeedback& out) noexcept override;
  [[nodiscard]] bool write(const MitCommand& command) noexcept override;

  // Sends the e-stop frame (0x150 = 0x01) and enters Fault(kEStop). RT-safe.
  void estop() noexcept;
  // Setup: sets the collision-protection level (0 off, 1–8) and reads it back (0x477 → 0x47B);
  // throws if the arm does not confirm within firmware_timeout_ms.
  std::array<uint8_t, kArmJoints> set_collision_level(const std::array<uint8_t, kArmJoints>& level);

  [[nodiscard]] const piper::FirmwareVersion& firmware() const { return firmware_; }
  [[nodiscard]] const piper::MitCodec& codec() const { return codec_; }
  [[nodiscard]] const piper::FeedbackImage& image() const { return image_; }
  [[nodiscard]] const PiperCounters& counters() const { return counters_; }
  [[nodiscard]] const PiperConfig& config() const { return config_; }

 private:
  void drain() noexcept;
  void decode(const CanFrame& f) noexcept;
  // The first stream whose age exceeds its limit (nullptr: all fresh); ages on the wall clock
  // alone unless discount_absence.
  [[nodiscard]] const char* stale_stream(int64_t now_ns, bool discount_absence) const noexcept;
  void note_streams() noexcept;
  [[nodiscard]] bool complete() const noexcept;
  void send_zero_torque() noexcept;
  void enter_fault(uint32_t code, const char* what) noexcept;

  PiperConfig config_;
  CanBus& bus_;
  const core::Clock& clock_;
  DeviceState state_ = DeviceState::kUnconfigured;
  Fault fault_{};
  piper::FirmwareVersion firmware_{};
  piper::MitCodec codec_{};
  piper::FeedbackImage image_{};
  PiperCounters counters_{};
  int64_t activated_ns_ = 0;
  // Watchdog streams, in FeedbackImage order: the three angle frames, six high-speed, six
  // low-speed, the status.
  static constexpr std::size_t kStreams =
      std::tuple_size_v<decltype(piper::FeedbackImage::angle_stamp_ns)> +
      std::tuple_size_v<decltype(piper::FeedbackImage::high_stamp_ns)> +
      std::tuple_size_v<decltype(piper::FeedbackImage::low_stamp_ns)> + 1;
  std::array<WatchedStream, kStreams> streams_{};
  HostAbsence absence_{};
  ArmVector last_qd_{};
};

}  // namespace openmaster::devices
