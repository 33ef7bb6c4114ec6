#include "record/ros_msgs.hpp"

namespace openmaster::record::ros {

Time Time::from_ns(int64_t t_ns) noexcept {
  constexpr int64_t kNsPerS = 1'000'000'000;
  int64_t s = t_ns / kNsPerS;
  int64_t ns = t_ns % kNsPerS;
  if (ns < 0) {
    ns += kNsPerS;
    s -= 1;
  }
  return Time{static_cast<int32_t>(s), static_cast<uint32_t>(ns)};
}

void encode(CdrWriter& w, const Time& m) noexcept {
  w.write(m.sec);
  w.write(m.nanosec);
}

void encode(CdrWriter& w, const Header& m) noexcept {
  encode(w, m.stamp);
  w.write_string(m.frame_id);
}

void encode(CdrWriter& w, const PoseStamped& m) noexcept {
  encode(w, m.header);
  w.write_array(std::span<const double>(m.position_m));
  w.write_array(std::span<const double>(m.orientation_xyzw));
}

void encode(CdrWriter& w, const JointState& m) noexcept {
  encode(w, m.header);
  w.write_string_sequence(std::span<const std::string>(m.name));
  w.write_sequence(std::span<const double>(m.position));
  w.write_sequence(std::span<const double>(m.velocity));
  w.write_sequence(std::span<const double>(m.effort));
}

void encode(CdrWriter& w, const Joy& m) noexcept {
  encode(w, m.header);
  w.write_sequence(std::span<const float>(m.axes));
  w.write_sequence(std::span<const int32_t>(m.buttons));
}

void encode(CdrWriter& w, const link::MasterState& m) noexcept {
  w.write(m.stamp_ns);
  w.write(m.seq);
  w.write(static_cast<uint8_t>(m.side));
  w.write(m.clutch);
  w.write(m.flags);
  w.write(m.version);
  w.write_array(std::span<const double>(m.position_W_m));
  w.write_array(std::span<const double>(m.orientation_W_xyzw));
  w.write_array(std::span<const double>(m.wrist_rad));
  w.write(m.grasp);
}

bool decode(CdrReader& r, Time& m) noexcept { return r.read(m.sec) && r.read(m.nanosec); }

bool decode(CdrReader& r, Header& m) { return decode(r, m.stamp) && r.read_string(m.frame_id); }

bool decode(CdrReader& r, PoseStamped& m) {
  return decode(r, m.header) && r.read_array(std::span<double>(m.position_m)) &&
         r.read_array(std::span<double>(m.orientation_xyzw));
}

bool decode(CdrReader& r, JointState& m) {
  return decode(r, m.header) && r.read_string_sequence(m.name) && r.read_sequence(m.position) &&
         r.read_sequence(m.velocity) && r.read_sequence(m.effort);
}

bool decode(CdrReader& r, Joy& m) {
  return decode(r, m.header) && r.read_sequence(m.axes) && r.read_sequence(m.buttons);
}

bool decode(CdrReader& r, link::MasterState& m) noexcept {
  uint8_t side = 0;
  const bool ok = r.read(m.stamp_ns) && r.read(m.seq) && r.read(side) && r.read(m.clutch) &&
                  r.read(m.flags) && r.read(m.version) &&
                  r.read_array(std::span<double>(m.position_W_m)) &&
                  r.read_array(std::span<double>(m.orientation_W_xyzw)) &&
                  r.read_array(std::span<double>(m.wrist_rad)) && r.read(m.grasp);
  m.side = static_cast<link::Side>(side);
  return ok;
}

}  // namespace openmaster::record::ros
