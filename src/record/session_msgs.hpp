#pragma once
// The project's recorded message types (msg/msg/*.msg) beyond MasterState, and their CDR
// encoders/decoders. Fixed-size structs: encoding on a control path never allocates.
// Declared in namespace record so that argument-dependent lookup finds them from
// RecordLane::push_message.

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "link/messages.hpp"
#include "record/cdr.hpp"
#include "record/ros_msgs.hpp"

namespace openmaster::record {

// openmaster_msgs/msg/WristState (index 0 = q7 axis, 1 = q8 axis).
struct WristStateMsg {
  int64_t stamp_ns = 0;
  uint8_t side = 0;
  uint8_t mode = 0;        // 0 motion-gated, 1 current-on
  uint8_t protection = 0;  // 0 normal, 1 derating, 2 cut-off
  bool motion_detected = false;
  std::array<double, 2> angle_rad{};
  std::array<double, 2> velocity_rad_s{};
  std::array<double, 2> current_command_a{};
  std::array<double, 2> current_reported_a{};
  std::array<double, 2> temperature_model_c{};
  std::array<double, 2> temperature_reported_c{};
  std::array<double, 2> copper_loss_w{};
  std::array<double, 2> duty{};
  bool operator==(const WristStateMsg&) const = default;
};

// openmaster_msgs/msg/GraspState.
struct GraspStateMsg {
  int64_t stamp_ns = 0;
  uint8_t side = 0;
  bool ok = false;
  double raw_deg = 0.0;
  double unwrapped_deg = 0.0;
  double grasp = 0.0;
  bool operator==(const GraspStateMsg&) const = default;
};

// openmaster_msgs/msg/ClutchState.
struct ClutchStateMsg {
  int64_t stamp_ns = 0;
  uint8_t side = 0;
  bool pedal_pressed = false;
  bool engaged = false;
  bool operator==(const ClutchStateMsg&) const = default;
};

// openmaster_msgs/msg/Timing.
struct TimingMsg {
  uint32_t seq = 0;
  uint8_t side = 0;
  int64_t sampled_ns = 0;
  int64_t published_ns = 0;
  int64_t received_ns = 0;
  int64_t target_updated_ns = -1;
  bool operator==(const TimingMsg&) const = default;
};

// openmaster_msgs/msg/OperatorTruth. `segment` is a NUL-padded label (no allocation).
struct OperatorTruthMsg {
  int64_t stamp_ns = 0;
  uint8_t side = 0;
  bool holding = false;
  bool wants_engaged = false;
  std::array<double, 3> hand_position_m{};
  std::array<double, 4> hand_orientation_xyzw{0, 0, 0, 1};
  double grasp_target = 0.0;
  std::array<char, 24> segment{};
  void set_segment(std::string_view s) noexcept;
  [[nodiscard]] std::string_view segment_view() const noexcept;
  bool operator==(const OperatorTruthMsg&) const = default;
};

// openmaster_msgs/msg/InstrumentState (the practice scene's instrument of one arm, frame S).
struct InstrumentStateMsg {
  int64_t stamp_ns = 0;
  uint8_t side = 0;
  int8_t held_piece = -1;
  bool touches_other_instrument = false;
  double wrist_pitch_rad = 0.0;
  double wrist_yaw_rad = 0.0;
  double jaw_a_rad = 0.0;
  double jaw_b_rad = 0.0;
  double jaw_command_rad = 0.0;
  std::array<double, 3> shaft_end_m{};
  std::array<double, 3> shaft_axis{0, 0, 1};
  std::array<double, 3> base_position_m{};
  double base_yaw_rad = 0.0;
  std::array<double, 3> grip_position_m{};
  std::array<double, 4> jaw_orientation_xyzw{0, 0, 0, 1};
  double pinch_force_n = 0.0;
  double tissue_force_n = 0.0;
  bool operator==(const InstrumentStateMsg&) const = default;
};

// openmaster_msgs/msg/PracticeObjects (frame S). At most kMaxPieces pieces (fixed storage, so
// encoding never allocates; one message fits a recording slot).
struct PracticeObjectsMsg {
  static constexpr std::size_t kMaxPieces = 12;
  int64_t stamp_ns = 0;
  std::array<double, 3> board_center_m{};
  std::array<double, 2> board_half_size_m{};
  std::array<double, 2> target_center_m{};
  double target_radius_m = 0.0;
  double piece_half_size_m = 0.0;
  uint32_t pieces = 0;  // used entries below
  std::array<std::array<double, 3>, kMaxPieces> piece_position_m{};
  std::array<std::array<double, 4>, kMaxPieces> piece_orientation_xyzw{};
  std::array<bool, kMaxPieces> piece_in_target{};
  bool operator==(const PracticeObjectsMsg&) const = default;
};

// openmaster_msgs/msg/TissueState (frame S). At most kMaxElements surface elements.
struct TissueStateMsg {
  static constexpr std::size_t kMaxElements = 72;
  int64_t stamp_ns = 0;
  std::array<double, 3> bed_center_m{};
  std::array<double, 3> bed_radii_m{};
  double element_radius_m = 0.0;
  double force_threshold_n = 0.0;
  double retraction_target_m = 0.0;
  double max_displacement_m = 0.0;
  uint32_t elements = 0;                                     // used entries below
  std::array<float, 3 * kMaxElements> element_position_m{};  // x y z per element
  bool operator==(const TissueStateMsg&) const = default;
};

void encode(CdrWriter& w, const WristStateMsg& m) noexcept;
void encode(CdrWriter& w, const GraspStateMsg& m) noexcept;
void encode(CdrWriter& w, const ClutchStateMsg& m) noexcept;
void encode(CdrWriter& w, const TimingMsg& m) noexcept;
void encode(CdrWriter& w, const OperatorTruthMsg& m) noexcept;
void encode(CdrWriter& w, const InstrumentStateMsg& m) noexcept;
void encode(CdrWriter& w, const PracticeObjectsMsg& m) noexcept;
void encode(CdrWriter& w, const TissueStateMsg& m) noexcept;
// openmaster_msgs/msg/ToolTarget and FollowerState (msg/msg/*.msg field order).
void encode(CdrWriter& w, const link::ToolTarget& m) noexcept;
void encode(CdrWriter& w, const link::FollowerState& m) noexcept;

bool decode(CdrReader& r, WristStateMsg& m) noexcept;
bool decode(CdrReader& r, GraspStateMsg& m) noexcept;
bool decode(CdrReader& r, ClutchStateMsg& m) noexcept;
bool decode(CdrReader& r, TimingMsg& m) noexcept;
bool decode(CdrReader& r, OperatorTruthMsg& m) noexcept;
// Sequences longer than the fixed storage are refused (false).
bool decode(CdrReader& r, InstrumentStateMsg& m) noexcept;
bool decode(CdrReader& r, PracticeObjectsMsg& m) noexcept;
bool decode(CdrReader& r, TissueStateMsg& m) noexcept;
bool decode(CdrReader& r, link::ToolTarget& m) noexcept;
bool decode(CdrReader& r, link::FollowerState& m) noexcept;

// A recorded message's payload decoded whole: the decoder accepted it and the reader met no error.
// Any message of the session layout (these, ros_msgs.hpp's and MasterState).
template <typename Msg>
bool decode_cdr(std::span<const uint8_t> data, Msg& out) {
  CdrReader r(data);
  using ros::decode;
  return decode(r, out) && r.ok();
}

}  // namespace openmaster::record
