#include "record/crc32.hpp"

#include <array>
#include <cstring>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace openmaster::record {
namespace {

// Slicing-by-8 tables: table[0] is the byte-at-a-time table; table[k][b] advances k more zero
// bytes, so eight input bytes are folded per step.
constexpr std::array<std::array<uint32_t, 256>, 8> make_tables() {
  std::array<std::array<uint32_t, 256>, 8> t{};
  for (uint32_t b = 0; b < 256; ++b) {
    uint32_t c = b;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? (c >> 1) ^ 0xEDB88320U : c >> 1;
    t[0][b] = c;
  }
  for (uint32_t b = 0; b < 256; ++b) {
    for (std::size_t k = 1; k < 8; ++k) t[k][b] = (t[k - 1][b] >> 8) ^ t[0][t[k - 1][b] & 0xFFU];
  }
  return t;
}

constexpr auto kTables = make_tables();

inline uint32_t load_le32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

uint32_t crc32_table(uint32_t prior, std::span<const uint8_t> bytes) noexcept {
  uint32_t c = ~prior;
  const uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  while (n >= 8) {
    const uint32_t lo = c ^ load_le32(p);
    const uint32_t hi = load_le32(p + 4);
    c = kTables[7][lo & 0xFFU] ^ kTables[6][(lo >> 8) & 0xFFU] ^ kTables[5][(lo >> 16) & 0xFFU] ^
        kTables[4][lo >> 24] ^ kTables[3][hi & 0xFFU] ^ kTables[2][(hi >> 8) & 0xFFU] ^
        kTables[1][(hi >> 16) & 0xFFU] ^ kTables[0][hi >> 24];
    p += 8;
    n -= 8;
  }
  while (n-- > 0) c = (c >> 8) ^ kTables[0][(c ^ *p++) & 0xFFU];
  return ~c;
}

#if defined(__x86_64__)
// Carry-less multiplication folding (PCLMULQDQ): four 128-bit lanes of the message are advanced
// 512 bits at a time by multiplying each lane's halves with x^(512±32) mod P, then folded into
// one lane (x^(128±32) mod P), and that lane plus the last bytes finish on the tables: a folded
// lane has the residue, at its place in the message, of everything before it. The constants are
// those powers of x modulo the CRC-32 polynomial, bit-reflected and shifted left by one (the
// reflected domain), as in the standard method for generic CRCs with PCLMULQDQ.
__attribute__((target("pclmul,sse4.1"))) inline __m128i load(const uint8_t* q) {
  return _mm_loadu_si128(reinterpret_cast<const __m128i*>(q));
}

// v's halves times k's (x^(D-32) for the high half, x^(D+32) for the low), plus the next block.
__attribute__((target("pclmul,sse4.1"))) inline __m128i fold(__m128i v, __m128i k, __m128i next) {
  return _mm_xor_si128(
      _mm_xor_si128(_mm_clmulepi64_si128(v, k, 0x00), _mm_clmulepi64_si128(v, k, 0x11)), next);
}

__attribute__((target("pclmul,sse4.1"))) uint32_t crc32_clmul(uint32_t prior,
                                                              std::span<const uint8_t> bytes) {
  const uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  const __m128i k512 = _mm_set_epi64x(0x1c6e41596LL, 0x154442bd4LL);  // x^(512-32), x^(512+32)
  const __m128i k128 = _mm_set_epi64x(0x0ccaa009eLL, 0x1751997d0LL);  // x^(128-32), x^(128+32)
  __m128i x0 = _mm_xor_si128(load(p), _mm_cvtsi32_si128(static_cast<int>(~prior)));
  __m128i x1 = load(p + 16);
  __m128i x2 = load(p + 32);
  __m128i x3 = load(p + 48);
  p += 64;
  n -= 64;
  while (n >= 64) {
    x0 = fold(x0, k512, load(p));
    x1 = fold(x1, k512, load(p + 16));
    x2 = fold(x2, k512, load(p + 32));
    x3 = fold(x3, k512, load(p + 48));
    p += 64;
    n -= 64;
  }
  __m128i x = fold(fold(fold(x0, k128, x1), k128, x2), k128, x3);
  while (n >= 16) {
    x = fold(x, k128, load(p));
    p += 16;
    n -= 16;
  }
  // The folded lane, then the last n < 16 bytes, through the tables from a zero state.
  std::array<uint8_t, 32> tail{};
  _mm_storeu_si128(reinterpret_cast<__m128i*>(tail.data()), x);
  std::memcpy(tail.data() + 16, p, n);
  return crc32_table(0xFFFFFFFFU, std::span<const uint8_t>(tail.data(), 16 + n));
}

bool have_clmul() noexcept {
  static const bool have = __builtin_cpu_supports("pclmul") && __builtin_cpu_supports("sse4.1");
  return have;
}
#endif

}  // namespace

uint32_t crc32_update(uint32_t prior, std::span<const uint8_t> bytes) noexcept {
#if defined(__x86_64__)
  if (bytes.size() >= 64 && have_clmul()) return crc32_clmul(prior, bytes);
#endif
  return crc32_table(prior, bytes);
}

}  // namespace openmaster::record
