#pragma once
// Endpoint adapter (one per hand): turns decoded MasterState samples into ToolTargets for the
// RCM controller (paper Eq. 4). Everything follower-specific lives here: frame conversion A,
// motion scale s, validity checks, clutch anchoring, jaw rate limiting.
//
// States (link::AdapterState) and transitions — the tested table:
//   Disabled --enable()--> Released                 (engaging needs a released sample first)
//   any      --disable()--> Disabled
//   Released --valid sample, clutch 1, release seen--> Engaged   (anchors p_m0, p_s0, R_m0, roll_0)
//   Engaged  --valid sample, clutch 0--> Released
//   Released/Engaged --stream failure (stale, decode, flags, gap)--> Fault(reason)
//   Engaged  --motion failure (jump, workspace, insertion depth, unreachable)--> Fault(reason)
//   any enabled --follower fault / estop()--> Fault(kFollowerFault / kEStop)
//   any enabled --set_second_source(true)--> Fault(kSecondSource), held while it stays set
//   Fault    --valid sample, clutch 0, no fault/estop latched--> Released
//   Fault    --valid sample, clutch 1--> Fault(kNeedsReengage)
// kEStop is cleared only by disable(). Outside Engaged the target holds at the measured tip.
// Second source (link::SourceGate saw another writer for this hand): the hand holds with
// kSecondSource as long as it is set (samples keep it held; stale or malformed streams do not
// change the reason); once cleared, recovery is a fault's: a released sample, then engage.
//
// Eq. 4: p_s = p_s0 + s·A·(p_m − p_m0); roll = roll_0 + roll_sign·twist(R_m0⁻¹·R_m about the tool
// axis), the twist unwrapped across ±π. While released the target is the measured tip, so a new
// engagement anchors at the instrument's current pose with no jump.
// Duplicates and reordered samples (seq not newer than the last accepted) are dropped: the
// target never moves backwards.
// Publisher restart (or a corrupted seq that decoded and jumped ahead): samples then look old and
// are dropped. When kResyncSamples of them arrive as one unbroken run (seq +1 each), the adapter
// adopts that sequence as a new stream: an engaged hand enters Fault(kSequenceGap) first, so the
// target holds and the operator must release and re-engage (the new anchor is the held tip: no
// jump). Isolated duplicates or reordered samples never form such a run and are only dropped.
// Event-driven; no allocation; not thread-safe.

#include <array>
#include <cstdint>

#include "core/se3.hpp"
#include "follower/follower_config.hpp"
#include "follower/port.hpp"
#include "link/messages.hpp"

namespace openmaster::follower {

enum class AdapterEvent : uint8_t {
  kNone = 0,
  kAccepted,  // sample accepted, target updated
  kDropped,   // duplicate or reordered sample, ignored
  kEngaged,   // this sample engaged (anchors taken)
  kReleased,  // this sample released the clutch
  kFaulted,   // a validity failure entered Fault
};

class EndpointAdapter {
 public:
  EndpointAdapter(link::Side side, const AdapterConfig& adapter, const ArmConfig& arm);

  void enable(int64_t now_ns);
  void disable();
  void estop();
  void set_follower_fault(bool fault, int64_t now_ns);
  // A second master-state source for this hand is present (true) or has gone (false).
  void set_second_source(bool present, int64_t now_ns);
  [[nodiscard]] bool second_source() const { return second_source_; }
  // The RCM controller refused the target (not reachable through the trocar): while engaged,
  // Fault(kWorkspace: outside the reachable workspace) and hold at the measured tip; the operator
  // releases and re-engages.
  void set_unreachable(int64_t now_ns);
  // Changes s; refused (false) while engaged or outside [scale_min, scale_max].
  [[nodiscard]] bool set_scale(double scale);

  // Measured instrument tip p_FI (m) and roll (rad) from the RCM side; call before each event.
  void set_measured(const core::Vec3& tip_F_m, double roll_rad);
  AdapterEvent on_master_state(const link::MasterState& sample, int64_t now_ns);
  AdapterEvent on_decode_error(int64_t now_ns);
  // Staleness check (call at least at the sample rate).
  AdapterEvent tick(int64_t now_ns);

  [[nodiscard]] const link::ToolTarget& target() const { return target_; }
  // The articulated instrument's wrist command (pitch, yaw), rad (AdapterConfig::instrument_wrist):
  // follows the master's wrist angles while engaged with a healthy wrist, holds otherwise.
  [[nodiscard]] const std::array<double, 2>& instrument_wrist_rad() const { return wrist_; }
  [[nodiscard]] link::AdapterState state() const { return state_; }
  [[nodiscard]] link::HoldReason reason() const { return reason_; }
  [[nodiscard]] double scale() const { return scale_; }
  [[nodiscard]] uint32_t dropped_samples() const { return dropped_; }
  [[nodiscard]] uint32_t lost_samples() const { return lost_; }
  // New streams adopted after a run of old-looking samples (publisher restarts).
  [[nodiscard]] uint32_t resyncs() const { return resyncs_; }
  // The time (ns) of the last valid sample (or of enable()); the stale window runs from it.
  [[nodiscard]] int64_t last_valid_rx_ns() const { return last_valid_rx_ns_; }

  // Unbroken run of samples behind the accepted sequence that is taken as a restarted publisher
  // (10 samples = 50 ms at 200 Hz).
  static constexpr uint32_t kResyncSamples = 10;
  // Fills state, reason, last master seq/stamp, measured tip/roll, target and jaw.
  void report(link::FollowerState& out) const;

 private:
  void enter_fault(link::HoldReason reason, int64_t now_ns);
  void hold_at_measured(int64_t now_ns);
  [[nodiscard]] link::HoldReason check_stream(const link::MasterState& s) const;
  void update_jaw(const link::MasterState& s, double dt_s);
  void update_wrist(const link::MasterState& s, double dt_s);
  // The roll target's twist accumulator from the master's orientation (frozen while the wrist
  // is not ok, re-anchored when it returns).
  void update_roll(const core::Quat& R_m, bool wrist_ok);

  link::Side side_;
  AdapterConfig cfg_;
  Port port_;
  core::Mat3 A_;
  core::Vec3 tool_axis_T_;
  core::Vec3 box_min_, box_max_;
  double scale_;

  link::AdapterState state_ = link::AdapterState::kDisabled;
  link::HoldReason reason_ = link::HoldReason::kDisabled;
  bool estop_ = false;
  bool follower_fault_ = false;
  bool second_source_ = false;
  bool release_seen_ = false;

  // Stream bookkeeping.
  bool have_seq_ = false;
  uint32_t last_seq_ = 0;
  int64_t last_stamp_ns_ = 0;
  int64_t last_valid_rx_ns_ = 0;
  int64_t last_accept_rx_ns_ = 0;
  core::Vec3 last_p_m_ = core::Vec3::Zero();
  uint32_t dropped_ = 0;
  uint32_t lost_ = 0;
  uint32_t resyncs_ = 0;
  uint32_t run_len_ = 0;   // length of the current run of old-looking consecutive samples
  uint32_t run_last_ = 0;  // seq of its last sample

  // Measured instrument.
  core::Vec3 tip_meas_ = core::Vec3::Zero();
  double roll_meas_ = 0.0;

  // Anchors (Eq. 4).
  core::Vec3 p_m0_ = core::Vec3::Zero();
  core::Vec3 p_s0_ = core::Vec3::Zero();
  core::Quat R_m0_ = core::Quat::Identity();
  double roll_0_ = 0.0;
  double twist_last_ = 0.0;
  double twist_acc_ = 0.0;
  bool wrist_ok_last_ = false;

  // Jaw ghost.
  double jaw_ = 0.0;
  bool jaw_slow_ = true;
  std::array<double, 2> wrist_{};  // instrument wrist command (pitch, yaw), rad

  link::ToolTarget target_;
};

}  // namespace openmaster::follower
