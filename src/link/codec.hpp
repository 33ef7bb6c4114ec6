#pragma once
// Wire codec of MasterState: exactly 96 bytes, little-endian (DESIGN.md §4). decode() validates
// every field and either fills the output completely or leaves it untouched and says why.

#include <cstddef>
#include <cstdint>
#include <span>

#include "link/messages.hpp"

namespace openmaster::link {

enum class DecodeError : uint8_t {
  kOk = 0,
  kWrongSize,       // not exactly 96 bytes
  kUnknownVersion,  // version byte is not kMasterStateVersion
  kBadSide,         // side not 0 (right) or 1 (left)
  kBadClutch,       // clutch not 0 or 1
  kReservedFlags,   // a reserved flag bit (4..7) is set
  kNonFinite,       // NaN or ±Inf in a floating-point field
  kQuaternionNorm,  // | |q| − 1 | > 1e-6
  kGraspRange,      // grasp outside [0, 1]
};

struct DecodeStatus {
  DecodeError error = DecodeError::kOk;
  const char* field = "";  // the offending field ("" when ok)
  [[nodiscard]] bool ok() const { return error == DecodeError::kOk; }
  explicit operator bool() const { return ok(); }
};

const char* decode_error_name(DecodeError e);

inline constexpr double kQuaternionNormTolerance = 1e-6;

// Writes exactly kMasterStateWireSize bytes. Does not validate (encode what you have; the
// receiver validates).
void encode(const MasterState& state, std::span<uint8_t, kMasterStateWireSize> out) noexcept;

// Validates and decodes. On error `out` is not modified.
[[nodiscard]] DecodeStatus decode(std::span<const uint8_t> bytes, MasterState& out) noexcept;

// Validation of an in-memory state by the same rules (used before publishing).
[[nodiscard]] DecodeStatus validate(const MasterState& state) noexcept;

}  // namespace openmaster::link
