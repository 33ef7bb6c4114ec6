#pragma once
// Little-endian record building and bounds-checked parsing for the MCAP writer and reader
// (internal to record/).

#include <cstdint>
#include <cstring>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "record/mcap_format.hpp"

namespace openmaster::record::mcap_io {

// Appends little-endian fields to a byte vector.
class Out {
 public:
  explicit Out(std::vector<uint8_t>& v) : v_(v) {}
  void u8(uint8_t x) { v_.push_back(x); }
  void u16(uint16_t x) { le(x); }
  void u32(uint32_t x) { le(x); }
  void u64(uint64_t x) { le(x); }
  void bytes(std::span<const uint8_t> b) { v_.insert(v_.end(), b.begin(), b.end()); }
  void str(std::string_view s) {
    u32(static_cast<uint32_t>(s.size()));
    v_.insert(v_.end(), s.begin(), s.end());
  }
  void string_map(const StringMap& m) {
    const std::size_t at = begin_length32();
    for (const auto& [k, val] : m) {
      str(k);
      str(val);
    }
    end_length32(at);
  }
  void u16_u64_map(const std::map<uint16_t, uint64_t>& m) {
    const std::size_t at = begin_length32();
    for (const auto& [k, val] : m) {
      u16(k);
      u64(val);
    }
    end_length32(at);
  }
  // Record framing: begin_record writes opcode and a length placeholder; end_record fills it.
  std::size_t begin_record(uint8_t opcode) {
    u8(opcode);
    const std::size_t at = v_.size();
    u64(0);
    return at;
  }
  void end_record(std::size_t at) { patch64(at, v_.size() - at - 8); }
  std::size_t begin_length32() {
    const std::size_t at = v_.size();
    u32(0);
    return at;
  }
  void end_length32(std::size_t at) {
    const auto n = static_cast<uint32_t>(v_.size() - at - 4);
    std::memcpy(v_.data() + at, &n, 4);
  }
  [[nodiscard]] std::size_t size() const { return v_.size(); }

 private:
  template <typename T>
  void le(T x) {
    uint8_t b[sizeof(T)];
    std::memcpy(b, &x, sizeof(T));  // little-endian host (checked in cdr.cpp)
    v_.insert(v_.end(), b, b + sizeof(T));
  }
  void patch64(std::size_t at, uint64_t x) { std::memcpy(v_.data() + at, &x, 8); }
  std::vector<uint8_t>& v_;
};

// Reads little-endian fields; any read past the end sets ok() false and yields zeros.
class In {
 public:
  explicit In(std::span<const uint8_t> b) : b_(b) {}
  uint8_t u8() { return le<uint8_t>(); }
  uint16_t u16() { return le<uint16_t>(); }
  uint32_t u32() { return le<uint32_t>(); }
  uint64_t u64() { return le<uint64_t>(); }
  std::string str() {
    const uint32_t n = u32();
    const auto s = take(n);
    return {reinterpret_cast<const char*>(s.data()), s.size()};
  }
  std::span<const uint8_t> take(uint64_t n) {
    if (!ok_ || n > remaining()) {
      ok_ = false;
      pos_ = b_.size();
      return {};
    }
    auto s = b_.subspan(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return s;
  }
  StringMap string_map() {
    StringMap m;
    In sub(take(u32()));
    while (ok_ && sub.ok() && sub.remaining() > 0) {
      std::string k = sub.str();
      std::string v = sub.str();
      if (sub.ok()) m.emplace(std::move(k), std::move(v));
    }
    if (!sub.ok()) ok_ = false;
    return m;
  }
  std::map<uint16_t, uint64_t> u16_u64_map() {
    std::map<uint16_t, uint64_t> m;
    In sub(take(u32()));
    while (ok_ && sub.ok() && sub.remaining() > 0) {
      const uint16_t k = sub.u16();
      const uint64_t v = sub.u64();
      if (sub.ok()) m[k] = v;
    }
    if (!sub.ok()) ok_ = false;
    return m;
  }
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::size_t remaining() const { return b_.size() - pos_; }
  [[nodiscard]] std::size_t pos() const { return pos_; }

 private:
  template <typename T>
  T le() {
    const auto s = take(sizeof(T));
    T x{};
    if (s.size() == sizeof(T)) std::memcpy(&x, s.data(), sizeof(T));
    return x;
  }
  std::span<const uint8_t> b_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

}  // namespace openmaster::record::mcap_io
