#include "record/cdr.hpp"

#include <algorithm>

namespace openmaster::record {

static_assert(std::endian::native == std::endian::little,
              "CdrWriter writes CDR_LE by copying host values; big-endian hosts are not supported");

namespace {
constexpr std::array<uint8_t, kCdrHeaderSize> kCdrLeHeader = {0x00, 0x01, 0x00, 0x00};
}

CdrWriter::CdrWriter(std::span<uint8_t> out) noexcept : data_(out.data()), capacity_(out.size()) {
  if (uint8_t* p = reserve(kCdrHeaderSize)) std::memcpy(p, kCdrLeHeader.data(), kCdrHeaderSize);
}

CdrWriter::CdrWriter(std::vector<uint8_t>& out) : grow_(&out) {
  out.clear();
  if (uint8_t* p = reserve(kCdrHeaderSize)) std::memcpy(p, kCdrLeHeader.data(), kCdrHeaderSize);
}

uint8_t* CdrWriter::reserve(std::size_t n) noexcept {
  if (!ok_) return nullptr;
  if (grow_ != nullptr) {
    try {
      grow_->resize(size_ + n);
    } catch (...) {
      ok_ = false;
      return nullptr;
    }
    uint8_t* p = grow_->data() + size_;
    size_ += n;
    return p;
  }
  if (n > capacity_ - size_) {
    ok_ = false;
    return nullptr;
  }
  uint8_t* p = data_ + size_;
  size_ += n;
  return p;
}

void CdrWriter::align(std::size_t n) noexcept {
  const std::size_t body = size_ - kCdrHeaderSize;
  const std::size_t pad = (n - body % n) % n;
  if (pad == 0) return;
  if (uint8_t* p = reserve(pad)) std::memset(p, 0, pad);
}

void CdrWriter::write_string(std::string_view s) noexcept {
  write(static_cast<uint32_t>(s.size() + 1));
  if (uint8_t* p = reserve(s.size() + 1)) {
    if (!s.empty()) std::memcpy(p, s.data(), s.size());
    p[s.size()] = 0;
  }
}

void CdrWriter::write_string_sequence(std::span<const std::string> values) noexcept {
  write(static_cast<uint32_t>(values.size()));
  for (const auto& s : values) write_string(s);
}

void CdrWriter::write_string_sequence(std::span<const std::string_view> values) noexcept {
  write(static_cast<uint32_t>(values.size()));
  for (const auto& s : values) write_string(s);
}

std::size_t CdrWriter::finish() noexcept {
  align(4);
  return ok_ ? size_ : 0;
}

const char* cdr_error_name(CdrError e) {
  switch (e) {
    case CdrError::kOk:
      return "ok";
    case CdrError::kBadHeader:
      return "bad encapsulation header";
    case CdrError::kTruncated:
      return "truncated";
    case CdrError::kBadString:
      return "bad string";
    case CdrError::kBadLength:
      return "bad sequence length";
  }
  return "?";
}

CdrReader::CdrReader(std::span<const uint8_t> bytes) noexcept : bytes_(bytes) {
  if (bytes.size() < kCdrHeaderSize || bytes[0] != 0x00 || bytes[1] > 0x01) {
    fail(CdrError::kBadHeader);
    pos_ = bytes.size();
    return;
  }
  swap_ = bytes[1] == 0x00;
  pos_ = kCdrHeaderSize;
}

bool CdrReader::read_count(uint32_t& n, std::size_t min_element_size) noexcept {
  if (!read(n)) return false;
  if (min_element_size > 0 && static_cast<uint64_t>(n) * min_element_size > remaining()) {
    return fail(CdrError::kBadLength);
  }
  return true;
}

bool CdrReader::read_string(std::string_view& out) noexcept {
  uint32_t n = 0;
  if (!read(n)) return false;
  if (n == 0) return fail(CdrError::kBadString);
  const uint8_t* p = take(n);
  if (p == nullptr) return false;
  if (p[n - 1] != 0) return fail(CdrError::kBadString);
  out = std::string_view(reinterpret_cast<const char*>(p), n - 1);
  return true;
}

bool CdrReader::read_string(std::string& out) {
  std::string_view v;
  if (!read_string(v)) return false;
  out.assign(v);
  return true;
}

bool CdrReader::read_string_sequence(std::vector<std::string>& out) {
  uint32_t n = 0;
  if (!read_count(n, 5)) return false;  // each string takes at least 4 (length) + 1 (NUL)
  out.resize(n);
  for (auto& s : out) {
    if (!read_string(s)) return false;
  }
  return true;
}

}  // namespace openmaster::record
