#pragma once
// The JSON commands the live page publishes on its client channels, parsed into values for the
// session that owns the console (runs on the live server thread; hand the result to the control
// side through a ring or atomics).
//
//   "/openmaster/control":  {"cmd":"engage"|"release"|"disable"|"estop"|"scale",
//                            "side":"right"|"left"|"both", "value":<scale, only for "scale">}
//     engage: the hand's pedal is held (enabling the adapter if disabled); release: pedal up;
//     disable: pedal up and the adapter disabled; estop: latched until disable; scale: motion
//     scale, accepted only while released.
//   "/openmaster/hands_on": {"cmd":"hand","side":"right"|"left","dx":m,"dy":m,"dz":m,
//                            "twist":-1..1,"yaw":-1..1,"grasp":0..1,"clutch":true|false}
//     dx/dy/dz: handle displacement since the previous message, in the page's scene frame
//     (= the console world frame W), m; twist: wrist twist command (the q7 direction), −1 … 1
//     (sign = direction); yaw: the same for the wrist's other axis (q8; optional, 0 if absent);
//     grasp: 0 open … 1 closed; clutch: pedal held.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace openmaster::live {

inline constexpr std::string_view kLiveControlTopic = "/openmaster/control";
inline constexpr std::string_view kLiveHandsOnTopic = "/openmaster/hands_on";

enum class LiveCommandKind : uint8_t { kEngage, kRelease, kDisable, kEstop, kScale, kHand };
enum class LiveSide : uint8_t { kRight, kLeft, kBoth };

// Whether a command for `side` addresses hand `hand` (0 right, 1 left).
constexpr bool for_hand(LiveSide side, std::size_t hand) noexcept {
  return side == LiveSide::kBoth || side == (hand == 0 ? LiveSide::kRight : LiveSide::kLeft);
}

struct LiveCommand {
  LiveCommandKind kind = LiveCommandKind::kEstop;
  LiveSide side = LiveSide::kBoth;
  double value = 0.0;                         // scale (kScale), dimensionless
  double dx_m = 0.0, dy_m = 0.0, dz_m = 0.0;  // kHand: handle displacement in W, m
  double twist = 0.0;                         // kHand: −1 … 1
  double yaw = 0.0;                           // kHand: −1 … 1
  double grasp = 0.0;                         // kHand: 0 open … 1 closed
  bool clutch = false;                        // kHand: pedal held
};

struct LiveCommandResult {
  bool ok = false;
  LiveCommand command;
  std::string error;  // why not (names the field), when !ok
};

// "engage", "release", "disable", "estop", "scale", "hand" (the JSON "cmd" value).
const char* live_command_name(LiveCommandKind kind);

// Parses one client message (topic + JSON payload). Never throws: malformed input, unknown
// commands, a hand command on the control topic (or the reverse), a side other than
// right/left (both only for control), non-finite numbers, scale outside (0, 1], twist or yaw
// outside [−1, 1], grasp outside [0, 1], or a displacement above 0.05 m per message are errors.
LiveCommandResult parse_live_command(std::string_view topic, std::span<const uint8_t> payload);

}  // namespace openmaster::live
