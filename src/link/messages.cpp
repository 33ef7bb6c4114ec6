#include "link/messages.hpp"

namespace openmaster::link {

const char* hold_reason_name(HoldReason r) {
  switch (r) {
    case HoldReason::kNone:
      return "none";
    case HoldReason::kDisabled:
      return "disabled";
    case HoldReason::kReleased:
      return "released";
    case HoldReason::kStale:
      return "stale stream";
    case HoldReason::kInvalidFlags:
      return "invalid flags";
    case HoldReason::kDecodeError:
      return "malformed sample";
    case HoldReason::kSequenceGap:
      return "sequence gap";
    case HoldReason::kJump:
      return "position jump";
    case HoldReason::kWorkspace:
      return "outside workspace";
    case HoldReason::kInsertionDepth:
      return "insertion depth";
    case HoldReason::kFollowerFault:
      return "follower fault";
    case HoldReason::kEStop:
      return "e-stop";
    case HoldReason::kNeedsReengage:
      return "re-engage required";
    case HoldReason::kSecondSource:
      return "second source";
  }
  return "unknown";
}

const char* adapter_state_name(AdapterState s) {
  switch (s) {
    case AdapterState::kDisabled:
      return "disabled";
    case AdapterState::kReleased:
      return "released";
    case AdapterState::kEngaged:
      return "engaged";
    case AdapterState::kFault:
      return "fault";
  }
  return "unknown";
}

}  // namespace openmaster::link
