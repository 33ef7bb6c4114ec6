#include "link/codec.hpp"

#include <bit>
#include <cmath>
#include <cstring>

namespace openmaster::link {

static_assert(std::endian::native == std::endian::little,
              "the wire codec assumes a little-endian host");

namespace {

template <typename T>
void put(uint8_t* out, std::size_t offset, T value) noexcept {
  std::memcpy(out + offset, &value, sizeof(T));
}
template <typename T>
T get(const uint8_t* in, std::size_t offset) noexcept {
  T value;
  std::memcpy(&value, in + offset, sizeof(T));
  return value;
}

// Byte offsets of DESIGN.md §4.
constexpr std::size_t kStamp = 0;
constexpr std::size_t kSeq = 8;
constexpr std::size_t kSide = 12;
constexpr std::size_t kClutch = 13;
constexpr std::size_t kFlags = 14;
constexpr std::size_t kVersion = 15;
constexpr std::size_t kPosition = 16;
constexpr std::size_t kOrientation = 40;
constexpr std::size_t kWrist = 72;
constexpr std::size_t kGrasp = 88;
static_assert(kGrasp + 8 == kMasterStateWireSize);

}  // namespace

const char* decode_error_name(DecodeError e) {
  switch (e) {
    case DecodeError::kOk:
      return "ok";
    case DecodeError::kWrongSize:
      return "wrong size";
    case DecodeError::kUnknownVersion:
      return "unknown version";
    case DecodeError::kBadSide:
      return "bad side";
    case DecodeError::kBadClutch:
      return "bad clutch value";
    case DecodeError::kReservedFlags:
      return "reserved flag bits set";
    case DecodeError::kNonFinite:
      return "non-finite value";
    case DecodeError::kQuaternionNorm:
      return "quaternion not unit";
    case DecodeError::kGraspRange:
      return "grasp outside [0,1]";
  }
  return "unknown error";
}

void encode(const MasterState& s, std::span<uint8_t, kMasterStateWireSize> out) noexcept {
  uint8_t* p = out.data();
  put<int64_t>(p, kStamp, s.stamp_ns);
  put<uint32_t>(p, kSeq, s.seq);
  put<uint8_t>(p, kSide, static_cast<uint8_t>(s.side));
  put<uint8_t>(p, kClutch, s.clutch);
  put<uint8_t>(p, kFlags, s.flags);
  put<uint8_t>(p, kVersion, s.version);
  for (std::size_t i = 0; i < 3; ++i) put<double>(p, kPosition + 8 * i, s.position_W_m[i]);
  for (std::size_t i = 0; i < 4; ++i) put<double>(p, kOrientation + 8 * i, s.orientation_W_xyzw[i]);
  for (std::size_t i = 0; i < 2; ++i) put<double>(p, kWrist + 8 * i, s.wrist_rad[i]);
  put<double>(p, kGrasp, s.grasp);
}

DecodeStatus validate(const MasterState& s) noexcept {
  if (s.version != kMasterStateVersion) return {DecodeError::kUnknownVersion, "version"};
  if (static_cast<uint8_t>(s.side) > 1) return {DecodeError::kBadSide, "side"};
  if (s.clutch > 1) return {DecodeError::kBadClutch, "clutch"};
  if ((s.flags & master_flags::kReservedMask) != 0) return {DecodeError::kReservedFlags, "flags"};
  static constexpr const char* kPositionNames[3] = {"position.x", "position.y", "position.z"};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!std::isfinite(s.position_W_m[i])) return {DecodeError::kNonFinite, kPositionNames[i]};
  }
  static constexpr const char* kOrientationNames[4] = {"orientation.x", "orientation.y",
                                                       "orientation.z", "orientation.w"};
  double norm2 = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const double c = s.orientation_W_xyzw[i];
    if (!std::isfinite(c)) return {DecodeError::kNonFinite, kOrientationNames[i]};
    norm2 += c * c;
  }
  if (std::abs(std::sqrt(norm2) - 1.0) > kQuaternionNormTolerance) {
    return {DecodeError::kQuaternionNorm, "orientation"};
  }
  static constexpr const char* kWristNames[2] = {"wrist.q7", "wrist.q8"};
  for (std::size_t i = 0; i < 2; ++i) {
    if (!std::isfinite(s.wrist_rad[i])) return {DecodeError::kNonFinite, kWristNames[i]};
  }
  if (!std::isfinite(s.grasp)) return {DecodeError::kNonFinite, "grasp"};
  if (s.grasp < 0.0 || s.grasp > 1.0) return {DecodeError::kGraspRange, "grasp"};
  return {};
}

DecodeStatus decode(std::span<const uint8_t> bytes, MasterState& out) noexcept {
  if (bytes.size() != kMasterStateWireSize) return {DecodeError::kWrongSize, "size"};
  const uint8_t* p = bytes.data();
  // The version decides the layout, so it is checked before anything else is interpreted.
  if (get<uint8_t>(p, kVersion) != kMasterStateVersion) {
    return {DecodeError::kUnknownVersion, "version"};
  }
  const uint8_t side = get<uint8_t>(p, kSide);
  if (side > 1) return {DecodeError::kBadSide, "side"};
  MasterState s;
  s.stamp_ns = get<int64_t>(p, kStamp);
  s.seq = get<uint32_t>(p, kSeq);
  s.side = static_cast<Side>(side);
  s.clutch = get<uint8_t>(p, kClutch);
  s.flags = get<uint8_t>(p, kFlags);
  s.version = get<uint8_t>(p, kVersion);
  for (std::size_t i = 0; i < 3; ++i) s.position_W_m[i] = get<double>(p, kPosition + 8 * i);
  for (std::size_t i = 0; i < 4; ++i)
    s.orientation_W_xyzw[i] = get<double>(p, kOrientation + 8 * i);
  for (std::size_t i = 0; i < 2; ++i) s.wrist_rad[i] = get<double>(p, kWrist + 8 * i);
  s.grasp = get<double>(p, kGrasp);
  const DecodeStatus status = validate(s);
  if (status.ok()) out = s;
  return status;
}

}  // namespace openmaster::link
