#pragma once
// CRC-32 as used by MCAP (and zlib): reflected polynomial 0xEDB88320, initial value and final
// xor 0xFFFFFFFF. crc32_update() chains: crc32(a ++ b) == crc32_update(crc32(a), b).

#include <cstddef>
#include <cstdint>
#include <span>

namespace openmaster::record {

// CRC-32 of `bytes`, continuing from the CRC `prior` of the bytes before them (0 to start).
[[nodiscard]] uint32_t crc32_update(uint32_t prior, std::span<const uint8_t> bytes) noexcept;

[[nodiscard]] inline uint32_t crc32(std::span<const uint8_t> bytes) noexcept {
  return crc32_update(0, bytes);
}

}  // namespace openmaster::record
