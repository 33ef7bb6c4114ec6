// Parquet's value encodings below the file structure (internal to src/dataset): the RLE /
// bit-packed hybrid (levels, dictionary indices, booleans), ULEB128, PLAIN numbers, and the
// page codecs. Decoders throw DecodeError with what is wrong; the reader adds file, row group,
// column and page.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "dataset/parquet.hpp"

namespace openmaster::dataset::parquet::detail {

class DecodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bits needed for values 0..max_value (0 for max_value 0).
[[nodiscard]] int bit_width(uint32_t max_value) noexcept;

// RLE / bit-packed hybrid (no length prefix): runs of ≥ 8 equal values as RLE runs, the rest in
// bit-packed groups of 8 (the last group padded with zeros).
void rle_encode(std::span<const uint32_t> values, int bit_width, std::string& out);
// Decodes `count` values from [data, data + size); throws DecodeError when the data ends first,
// a run header is malformed, or a value exceeds max_value.
void rle_decode(const uint8_t* data, std::size_t size, int bit_width, std::size_t count,
                uint32_t max_value, std::vector<uint32_t>& out);

void put_uleb128(uint64_t v, std::string& out);

template <typename T>
void put_le(T v, std::string& out) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // little-endian host (x86-64, aarch64)
  out.append(b, sizeof(T));
}

// Page codecs: compresses `in` to `out` (replaced); decompresses to exactly `expected` bytes.
void compress(Codec codec, std::string_view in, std::string& out, int zstd_level);
void decompress(Codec codec, const uint8_t* in, std::size_t size, std::size_t expected,
                std::vector<uint8_t>& out);

}  // namespace openmaster::dataset::parquet::detail
