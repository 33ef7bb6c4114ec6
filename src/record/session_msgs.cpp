#include "record/session_msgs.hpp"

#include <algorithm>
#include <cstring>

namespace openmaster::record {

namespace {
template <std::size_t N>
void put(CdrWriter& w, const std::array<double, N>& a) noexcept {
  w.write_array(std::span<const double>(a));
}
template <std::size_t N>
bool get(CdrReader& r, std::array<double, N>& a) noexcept {
  return r.read_array(std::span<double>(a));
}
}  // namespace

void OperatorTruthMsg::set_segment(std::string_view s) noexcept {
  segment.fill('\0');
  std::memcpy(segment.data(), s.data(), std::min(s.size(), segment.size() - 1));
}
std::string_view OperatorTruthMsg::segment_view() const noexcept {
  return {segment.data(), strnlen(segment.data(), segment.size())};
}

void encode(CdrWriter& w, const WristStateMsg& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.side);
  w.write(m.mode);
  w.write(m.protection);
  w.write(m.motion_detected);
  put(w, m.angle_rad);
  put(w, m.velocity_rad_s);
  put(w, m.current_command_a);
  put(w, m.current_reported_a);
  put(w, m.temperature_model_c);
  put(w, m.temperature_reported_c);
  put(w, m.copper_loss_w);
  put(w, m.duty);
}
bool decode(CdrReader& r, WristStateMsg& m) noexcept {
  return r.read(m.stamp_ns) && r.read(m.side) && r.read(m.mode) && r.read(m.protection) &&
         r.read(m.motion_detected) && get(r, m.angle_rad) && get(r, m.velocity_rad_s) &&
         get(r, m.current_command_a) && get(r, m.current_reported_a) &&
         get(r, m.temperature_model_c) && get(r, m.temperature_reported_c) &&
         get(r, m.copper_loss_w) && get(r, m.duty);
}

void encode(CdrWriter& w, const GraspStateMsg& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.side);
  w.write(m.ok);
  w.write(m.raw_deg);
  w.write(m.unwrapped_deg);
  w.write(m.grasp);
}
bool decode(CdrReader& r, GraspStateMsg& m) noexcept {
  return r.read(m.stamp_ns) && r.read(m.side) && r.read(m.ok) && r.read(m.raw_deg) &&
         r.read(m.unwrapped_deg) && r.read(m.grasp);
}

void encode(CdrWriter& w, const ClutchStateMsg& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.side);
  w.write(m.pedal_pressed);
  w.write(m.engaged);
}
bool decode(CdrReader& r, ClutchStateMsg& m) noexcept {
  return r.read(m.stamp_ns) && r.read(m.side) && r.read(m.pedal_pressed) && r.read(m.engaged);
}

void encode(CdrWriter& w, const TimingMsg& m) noexcept {
  w.write(m.seq);
  w.write(m.side);
  w.write(m.sampled_ns);
  w.write(m.published_ns);
  w.write(m.received_ns);
  w.write(m.target_updated_ns);
}
bool decode(CdrReader& r, TimingMsg& m) noexcept {
  return r.read(m.seq) && r.read(m.side) && r.read(m.sampled_ns) && r.read(m.published_ns) &&
         r.read(m.received_ns) && r.read(m.target_updated_ns);
}

void encode(CdrWriter& w, const OperatorTruthMsg& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.side);
  w.write(m.holding);
  w.write(m.wants_engaged);
  put(w, m.hand_position_m);
  put(w, m.hand_orientation_xyzw);
  w.write(m.grasp_target);
  w.write_string(m.segment_view());
}
bool decode(CdrReader& r, OperatorTruthMsg& m) noexcept {
  std::string_view segment;
  if (!(r.read(m.stamp_ns) && r.read(m.side) && r.read(m.holding) && r.read(m.wants_engaged) &&
        get(r, m.hand_position_m) && get(r, m.hand_orientation_xyzw) && r.read(m.grasp_target) &&
        r.read_string(segment))) {
    return false;
  }
  m.set_segment(segment);
  return true;
}

void encode(CdrWriter& w, const InstrumentStateMsg& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.side);
  w.write(m.held_piece);
  w.write(m.touches_other_instrument);
  w.write(m.wrist_pitch_rad);
  w.write(m.wrist_yaw_rad);
  w.write(m.jaw_a_rad);
  w.write(m.jaw_b_rad);
  w.write(m.jaw_command_rad);
  put(w, m.shaft_end_m);
  put(w, m.shaft_axis);
  put(w, m.base_position_m);
  w.write(m.base_yaw_rad);
  put(w, m.grip_position_m);
  put(w, m.jaw_orientation_xyzw);
  w.write(m.pinch_force_n);
  w.write(m.tissue_force_n);
}
bool decode(CdrReader& r, InstrumentStateMsg& m) noexcept {
  return r.read(m.stamp_ns) && r.read(m.side) && r.read(m.held_piece) &&
         r.read(m.touches_other_instrument) && r.read(m.wrist_pitch_rad) &&
         r.read(m.wrist_yaw_rad) && r.read(m.jaw_a_rad) && r.read(m.jaw_b_rad) &&
         r.read(m.jaw_command_rad) && get(r, m.shaft_end_m) && get(r, m.shaft_axis) &&
         get(r, m.base_position_m) && r.read(m.base_yaw_rad) && get(r, m.grip_position_m) &&
         get(r, m.jaw_orientation_xyzw) && r.read(m.pinch_force_n) && r.read(m.tissue_force_n);
}

void encode(CdrWriter& w, const PracticeObjectsMsg& m) noexcept {
  const std::size_t n = std::min<std::size_t>(m.pieces, PracticeObjectsMsg::kMaxPieces);
  w.write(m.stamp_ns);
  put(w, m.board_center_m);
  put(w, m.board_half_size_m);
  put(w, m.target_center_m);
  w.write(m.target_radius_m);
  w.write(m.piece_half_size_m);
  w.write(static_cast<uint32_t>(3 * n));
  for (std::size_t k = 0; k < n; ++k) put(w, m.piece_position_m[k]);
  w.write(static_cast<uint32_t>(4 * n));
  for (std::size_t k = 0; k < n; ++k) put(w, m.piece_orientation_xyzw[k]);
  w.write_sequence(std::span<const bool>(m.piece_in_target.data(), n));
}
bool decode(CdrReader& r, PracticeObjectsMsg& m) noexcept {
  uint32_t n3 = 0, n4 = 0, n1 = 0;
  if (!(r.read(m.stamp_ns) && get(r, m.board_center_m) && get(r, m.board_half_size_m) &&
        get(r, m.target_center_m) && r.read(m.target_radius_m) && r.read(m.piece_half_size_m) &&
        r.read_count(n3, sizeof(double)))) {
    return false;
  }
  if (n3 % 3 != 0 || n3 / 3 > PracticeObjectsMsg::kMaxPieces) return false;
  m.pieces = n3 / 3;
  for (std::size_t k = 0; k < m.pieces; ++k) {
    if (!get(r, m.piece_position_m[k])) return false;
  }
  if (!r.read_count(n4, sizeof(double)) || n4 != 4 * m.pieces) return false;
  for (std::size_t k = 0; k < m.pieces; ++k) {
    if (!get(r, m.piece_orientation_xyzw[k])) return false;
  }
  if (!r.read_count(n1, 1) || n1 != m.pieces) return false;
  return r.read_array(std::span<bool>(m.piece_in_target.data(), m.pieces));
}

void encode(CdrWriter& w, const TissueStateMsg& m) noexcept {
  const std::size_t n = std::min<std::size_t>(m.elements, TissueStateMsg::kMaxElements);
  w.write(m.stamp_ns);
  put(w, m.bed_center_m);
  put(w, m.bed_radii_m);
  w.write(m.element_radius_m);
  w.write(m.force_threshold_n);
  w.write(m.retraction_target_m);
  w.write(m.max_displacement_m);
  w.write_sequence(std::span<const float>(m.element_position_m.data(), 3 * n));
}
bool decode(CdrReader& r, TissueStateMsg& m) noexcept {
  uint32_t n3 = 0;
  if (!(r.read(m.stamp_ns) && get(r, m.bed_center_m) && get(r, m.bed_radii_m) &&
        r.read(m.element_radius_m) && r.read(m.force_threshold_n) &&
        r.read(m.retraction_target_m) && r.read(m.max_displacement_m) &&
        r.read_count(n3, sizeof(float)))) {
    return false;
  }
  if (n3 % 3 != 0 || n3 / 3 > TissueStateMsg::kMaxElements) return false;
  m.elements = n3 / 3;
  return r.read_array(std::span<float>(m.element_position_m.data(), n3));
}

void encode(CdrWriter& w, const link::ToolTarget& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.source_stamp_ns);
  w.write(m.source_seq);
  w.write(static_cast<uint8_t>(m.side));
  w.write(m.hold);
  put(w, m.tip_F_m);
  w.write(m.roll_rad);
  w.write(m.jaw);
}
bool decode(CdrReader& r, link::ToolTarget& m) noexcept {
  uint8_t side = 0;
  if (!(r.read(m.stamp_ns) && r.read(m.source_stamp_ns) && r.read(m.source_seq) && r.read(side) &&
        r.read(m.hold) && get(r, m.tip_F_m) && r.read(m.roll_rad) && r.read(m.jaw))) {
    return false;
  }
  m.side = side == 0 ? link::Side::kRight : link::Side::kLeft;
  return true;
}

void encode(CdrWriter& w, const link::FollowerState& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.last_master_stamp_ns);
  w.write(m.seq);
  w.write(m.last_master_seq);
  w.write(static_cast<uint8_t>(m.side));
  w.write(static_cast<uint8_t>(m.state));
  w.write(static_cast<uint8_t>(m.reason));
  w.write(m.version);
  w.write(uint32_t{0});  // reserved
  put(w, m.tip_F_m);
  put(w, m.target_F_m);
  w.write(m.roll_rad);
  w.write(m.jaw);
  w.write(m.rcm_deviation_m);
}
bool decode(CdrReader& r, link::FollowerState& m) noexcept {
  uint8_t side = 0, state = 0, reason = 0;
  uint32_t reserved = 0;
  if (!(r.read(m.stamp_ns) && r.read(m.last_master_stamp_ns) && r.read(m.seq) &&
        r.read(m.last_master_seq) && r.read(side) && r.read(state) && r.read(reason) &&
        r.read(m.version) && r.read(reserved) && get(r, m.tip_F_m) && get(r, m.target_F_m) &&
        r.read(m.roll_rad) && r.read(m.jaw) && r.read(m.rcm_deviation_m))) {
    return false;
  }
  m.side = side == 0 ? link::Side::kRight : link::Side::kLeft;
  m.state = static_cast<link::AdapterState>(state);
  m.reason = static_cast<link::HoldReason>(reason);
  return true;
}

}  // namespace openmaster::record
