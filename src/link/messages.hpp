#pragma once
// The messages that cross between the operator side and the patient side (DESIGN.md §1, §4).
// Frames: W console world, T tool (handle point), F follower base, P trocar port, I instrument tip.
// Units: SI; stamps are int64 ns from the sender's core::Clock.

#include <array>
#include <cstdint>

namespace openmaster::link {

enum class Side : uint8_t { kRight = 0, kLeft = 1 };
inline constexpr const char* side_name(Side s) { return s == Side::kRight ? "right" : "left"; }

// MasterState flag bits (DESIGN.md §4). Bits 4..7 are reserved and must be zero.
namespace master_flags {
inline constexpr uint8_t kValid = 1U << 0;    // the sample as a whole is usable
inline constexpr uint8_t kWristOk = 1U << 1;  // wrist motors healthy, q7/q8 trustworthy
inline constexpr uint8_t kGraspOk = 1U << 2;  // grasp stream fresh and in range
inline constexpr uint8_t kArmOk = 1U << 3;    // leader arm feedback fresh, controller not faulted
inline constexpr uint8_t kAll = kValid | kWristOk | kGraspOk | kArmOk;
inline constexpr uint8_t kReservedMask = static_cast<uint8_t>(~kAll);
}  // namespace master_flags

inline constexpr uint8_t kMasterStateVersion = 1;
inline constexpr std::size_t kMasterStateWireSize = 96;

// One hand's operator state, 200 Hz. Wire layout (96 bytes, little-endian, no padding):
//   0 stamp_ns int64 | 8 seq uint32 | 12 side uint8 | 13 clutch uint8 | 14 flags uint8 |
//   15 version uint8 | 16 position float64[3] | 40 orientation float64[4] (x y z w) |
//   72 wrist float64[2] | 88 grasp float64
struct MasterState {
  int64_t stamp_ns = 0;      // sender clock at sampling, ns
  uint32_t seq = 0;          // +1 per sample, per hand
  Side side = Side::kRight;  // which hand
  uint8_t clutch = 0;        // 1 engaged (following), 0 released
  uint8_t flags = 0;         // master_flags bits
  uint8_t version = kMasterStateVersion;
  std::array<double, 3> position_W_m{};                  // p_WT: tool point in W, m
  std::array<double, 4> orientation_W_xyzw{0, 0, 0, 1};  // R_WT as quaternion x, y, z, w
  std::array<double, 2> wrist_rad{};                     // q7, q8 with configured signs, rad
  double grasp = 0.0;                                    // 0 open … 1 closed

  [[nodiscard]] bool engaged() const { return clutch == 1; }
  [[nodiscard]] bool has(uint8_t flag) const { return (flags & flag) == flag; }
  bool operator==(const MasterState&) const = default;
};

// Why an adapter holds its follower instead of following (patient side).
enum class HoldReason : uint8_t {
  kNone = 0,        // following
  kDisabled,        // adapter not enabled by the operator/session
  kReleased,        // clutch released: target tracks the measured tip
  kStale,           // no valid MasterState within the staleness window
  kInvalidFlags,    // a sample arrived with valid/arm-ok cleared
  kDecodeError,     // malformed bytes (wrong size, NaN, bad quaternion, …)
  kSequenceGap,     // too many samples lost in a row
  kJump,            // per-sample position jump above the limit
  kWorkspace,       // target outside the workspace box
  kInsertionDepth,  // target outside the insertion-depth range
  kFollowerFault,   // follower controller reports a fault
  kEStop,           // emergency stop latched
  kNeedsReengage,   // after a fault: clutch must be released and re-engaged
  kSecondSource,    // a second master-state writer publishes for this hand (link::SourceGate)
};
inline constexpr HoldReason kLastHoldReason = HoldReason::kSecondSource;
const char* hold_reason_name(HoldReason r);

// Patient-side adapter → RCM controller, per hand.
struct ToolTarget {
  int64_t stamp_ns = 0;         // adapter clock when the target was computed, ns
  int64_t source_stamp_ns = 0;  // MasterState.stamp_ns this target came from, ns
  uint32_t source_seq = 0;      // MasterState.seq this target came from
  Side side = Side::kRight;
  bool hold = true;                 // true: hold at the measured pose, position/roll not valid
  std::array<double, 3> tip_F_m{};  // p_FI: instrument tip target in follower base F, m
  double roll_rad = 0.0;            // instrument roll about the shaft axis, rad (absolute)
  double jaw = 0.0;                 // jaw aperture command, 0 open … 1 closed
  bool operator==(const ToolTarget&) const = default;
};

// Adapter states (patient side), reported in FollowerState.
enum class AdapterState : uint8_t { kDisabled = 0, kReleased = 1, kEngaged = 2, kFault = 3 };
const char* adapter_state_name(AdapterState s);

inline constexpr uint8_t kFollowerStateVersion = 1;

// Follower → console (display, logging), per hand, at the adapter's rate.
struct FollowerState {
  int64_t stamp_ns = 0;  // follower clock, ns
  uint32_t seq = 0;      // +1 per sample, per hand
  Side side = Side::kRight;
  AdapterState state = AdapterState::kDisabled;
  HoldReason reason = HoldReason::kDisabled;
  uint8_t version = kFollowerStateVersion;
  uint32_t last_master_seq = 0;        // last MasterState.seq accepted
  int64_t last_master_stamp_ns = 0;    // its stamp_ns (sender clock)
  std::array<double, 3> tip_F_m{};     // measured instrument tip in F, m
  std::array<double, 3> target_F_m{};  // current tip target in F, m
  double roll_rad = 0.0;               // measured instrument roll, rad
  double jaw = 0.0;                    // jaw aperture command, 0 … 1
  double rcm_deviation_m = 0.0;        // distance of the shaft line from the trocar, m
  bool operator==(const FollowerState&) const = default;
};

}  // namespace openmaster::link
