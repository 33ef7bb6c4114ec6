#pragma once
// CDR (XCDR1, OMG "plain CDR") as ROS 2 puts it on the wire and in MCAP `cdr` channels
// (reference/ecosystem.md §3.3):
//  - a 4-byte encapsulation header 00 01 00 00 (CDR_LE), then the body;
//  - every primitive is aligned to its own size (up to 8) relative to the start of the body;
//  - string: uint32 length including the terminating NUL, the bytes, NUL;
//  - sequence: uint32 element count, then the elements (an empty sequence adds no padding for its
//    elements); fixed arrays: the elements only; nested structs: fields inline;
//  - finish() pads the body with zeros to a multiple of 4 bytes, as ROS does.
//
// CdrWriter writes into a caller-owned fixed buffer (never allocates: safe on the control path;
// overflow sets ok() = false and stops writing) or into a growing std::vector (offline tools).
// CdrReader reads either endianness (byte 1 of the header: 1 little, 0 big) and never reads past
// the end; the first error sticks and is reported by error().

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace openmaster::record {

inline constexpr std::size_t kCdrHeaderSize = 4;

template <typename T>
concept CdrPrimitive = std::is_arithmetic_v<T> &&
    (sizeof(T) == 1 || sizeof(T) == 2 || sizeof(T) == 4 || sizeof(T) == 8);

class CdrWriter {
 public:
  // Fixed buffer: writes at most out.size() bytes; never allocates.
  explicit CdrWriter(std::span<uint8_t> out) noexcept;
  // Growing buffer: `out` is cleared and grows as needed.
  explicit CdrWriter(std::vector<uint8_t>& out);

  template <CdrPrimitive T>
  void write(T value) noexcept {
    align(sizeof(T));
    if (uint8_t* p = reserve(sizeof(T))) {
      if constexpr (std::is_same_v<T, bool>) {
        *p = value ? 1 : 0;
      } else {
        std::memcpy(p, &value, sizeof(T));  // host is little-endian (checked in cdr.cpp)
      }
    }
  }
  void write_string(std::string_view s) noexcept;
  // Fixed-size array: elements only.
  template <CdrPrimitive T>
  void write_array(std::span<const T> values) noexcept {
    if (values.empty()) return;
    align(sizeof(T));
    if (uint8_t* p = reserve(values.size_bytes()))
      std::memcpy(p, values.data(), values.size_bytes());
  }
  // Sequence: uint32 count, then elements.
  template <CdrPrimitive T>
  void write_sequence(std::span<const T> values) noexcept {
    write(static_cast<uint32_t>(values.size()));
    write_array(values);
  }
  void write_string_sequence(std::span<const std::string> values) noexcept;
  void write_string_sequence(std::span<const std::string_view> values) noexcept;

  // Pads the body to a multiple of 4 and returns the total size (header included); 0 on overflow.
  std::size_t finish() noexcept;

  [[nodiscard]] bool ok() const noexcept { return ok_; }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }  // bytes so far, header incl.

 private:
  void align(std::size_t n) noexcept;
  uint8_t* reserve(std::size_t n) noexcept;

  uint8_t* data_ = nullptr;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
  std::vector<uint8_t>* grow_ = nullptr;
  bool ok_ = true;
};

enum class CdrError : uint8_t {
  kOk = 0,
  kBadHeader,  // shorter than 4 bytes or not a CDR_LE/CDR_BE encapsulation
  kTruncated,  // a field runs past the end of the buffer
  kBadString,  // string length 0 or missing terminating NUL
  kBadLength,  // sequence count larger than the remaining bytes could hold
};
const char* cdr_error_name(CdrError e);

class CdrReader {
 public:
  explicit CdrReader(std::span<const uint8_t> bytes) noexcept;

  template <CdrPrimitive T>
  bool read(T& out) noexcept {
    if (!align(sizeof(T))) return false;
    const uint8_t* p = take(sizeof(T));
    if (p == nullptr) return false;
    if constexpr (std::is_same_v<T, bool>) {
      out = *p != 0;
    } else {
      std::array<uint8_t, sizeof(T)> raw;
      std::memcpy(raw.data(), p, sizeof(T));
      if (swap_) std::reverse(raw.begin(), raw.end());
      std::memcpy(&out, raw.data(), sizeof(T));
    }
    return true;
  }
  // The view points into the buffer given to the constructor (without the NUL).
  bool read_string(std::string_view& out) noexcept;
  bool read_string(std::string& out);
  template <CdrPrimitive T>
  bool read_array(std::span<T> out) noexcept {
    for (T& v : out) {
      if (!read(v)) return false;
    }
    return true;
  }
  template <CdrPrimitive T>
  bool read_sequence(std::vector<T>& out) {
    uint32_t n = 0;
    if (!read_count(n, sizeof(T))) return false;
    out.resize(n);
    return read_array(std::span<T>(out));
  }
  bool read_string_sequence(std::vector<std::string>& out);
  // Reads a sequence count and checks that `n` elements of at least `min_element_size` bytes fit.
  bool read_count(uint32_t& n, std::size_t min_element_size) noexcept;

  [[nodiscard]] bool ok() const noexcept { return error_ == CdrError::kOk; }
  [[nodiscard]] CdrError error() const noexcept { return error_; }
  [[nodiscard]] bool little_endian() const noexcept { return !swap_; }
  [[nodiscard]] std::size_t remaining() const noexcept { return bytes_.size() - pos_; }
  [[nodiscard]] std::size_t body_offset() const noexcept { return pos_ - kCdrHeaderSize; }

 private:
  // Inline (a long recording's reading is mostly these): CDR aligns to 1, 2, 4 or 8 bytes, so the
  // padding is a mask, not a division.
  bool align(std::size_t n) noexcept {
    if (!ok()) return false;
    const std::size_t body = pos_ - kCdrHeaderSize;
    const std::size_t pad = (n & (n - 1)) == 0 ? (0 - body) & (n - 1) : (n - body % n) % n;
    if (pad > remaining()) return fail(CdrError::kTruncated);
    pos_ += pad;
    return true;
  }
  const uint8_t* take(std::size_t n) noexcept {
    if (!ok()) return nullptr;
    if (n > remaining()) {
      fail(CdrError::kTruncated);
      return nullptr;
    }
    const uint8_t* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }
  bool fail(CdrError e) noexcept {
    if (error_ == CdrError::kOk) error_ = e;
    return false;
  }

  std::span<const uint8_t> bytes_;
  std::size_t pos_ = 0;
  bool swap_ = false;
  CdrError error_ = CdrError::kOk;
};

}  // namespace openmaster::record
