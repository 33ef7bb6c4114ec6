#pragma once
// Standard ROS 2 messages used in recordings and on the wire, with their CDR encoders/decoders
// (reference/ecosystem.md §3.4). Field order and types follow the .msg definitions exactly; the
// matching definition texts are in schema_catalogue.hpp.
//
// encode() never allocates when given a CdrWriter over a fixed buffer, so a control loop can
// fill a preallocated message (same frame_id, same number of joints) and encode it every cycle.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "link/messages.hpp"
#include "record/cdr.hpp"

namespace openmaster::record::ros {

// builtin_interfaces/msg/Time: seconds and nanoseconds, nanosec in [0, 1e9).
struct Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;
  // −1.7 s → {−2, 300000000}.
  [[nodiscard]] static Time from_ns(int64_t t_ns) noexcept;
  [[nodiscard]] int64_t to_ns() const noexcept {
    return static_cast<int64_t>(sec) * 1'000'000'000 + nanosec;
  }
  bool operator==(const Time&) const = default;
};

// std_msgs/msg/Header.
struct Header {
  Time stamp;
  std::string frame_id;
  bool operator==(const Header&) const = default;
};

// geometry_msgs/msg/PoseStamped = Header + Pose {Point position, Quaternion orientation}.
struct PoseStamped {
  Header header;
  std::array<double, 3> position_m{};                  // Point x, y, z, m (in header.frame_id)
  std::array<double, 4> orientation_xyzw{0, 0, 0, 1};  // Quaternion x, y, z, w
  bool operator==(const PoseStamped&) const = default;
};

// sensor_msgs/msg/JointState: names and per-joint position (rad or m), velocity, effort (N·m, N).
struct JointState {
  Header header;
  std::vector<std::string> name;
  std::vector<double> position;
  std::vector<double> velocity;
  std::vector<double> effort;
  bool operator==(const JointState&) const = default;
};

// sensor_msgs/msg/Joy: axes (float32) and buttons (int32); clutch pedal: buttons[0] 1 pressed.
struct Joy {
  Header header;
  std::vector<float> axes;
  std::vector<int32_t> buttons;
  bool operator==(const Joy&) const = default;
};

void encode(CdrWriter& w, const Time& m) noexcept;
void encode(CdrWriter& w, const Header& m) noexcept;
void encode(CdrWriter& w, const PoseStamped& m) noexcept;
void encode(CdrWriter& w, const JointState& m) noexcept;
void encode(CdrWriter& w, const Joy& m) noexcept;
// openmaster_msgs/msg/MasterState: its CDR body is exactly the 96-byte wire form (DESIGN.md §4).
void encode(CdrWriter& w, const link::MasterState& m) noexcept;

bool decode(CdrReader& r, Time& m) noexcept;
bool decode(CdrReader& r, Header& m);
bool decode(CdrReader& r, PoseStamped& m);
bool decode(CdrReader& r, JointState& m);
bool decode(CdrReader& r, Joy& m);
bool decode(CdrReader& r, link::MasterState& m) noexcept;  // raw fields, not validated

// Whole message with encapsulation header into a fixed buffer: returns the size, 0 if it does
// not fit. Never allocates.
template <typename Msg>
std::size_t encode_message(const Msg& m, std::span<uint8_t> out) noexcept {
  CdrWriter w(out);
  encode(w, m);
  return w.finish();
}

template <typename Msg>
std::vector<uint8_t> encode_message(const Msg& m) {
  std::vector<uint8_t> out;
  CdrWriter w(out);
  encode(w, m);
  w.finish();
  return out;
}

// Decodes a whole message (with header). On failure returns the error; `m` may be partly filled.
template <typename Msg>
CdrError decode_message(std::span<const uint8_t> bytes, Msg& m) {
  CdrReader r(bytes);
  decode(r, m);
  return r.error();
}

}  // namespace openmaster::record::ros
