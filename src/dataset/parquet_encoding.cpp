#include "dataset/parquet_encoding.hpp"

#include <snappy.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>

namespace openmaster::dataset::parquet::detail {

int bit_width(uint32_t max_value) noexcept {
  int w = 0;
  while (max_value != 0) {
    ++w;
    max_value >>= 1;
  }
  return w;
}

void put_uleb128(uint64_t v, std::string& out) {
  do {
    uint8_t b = v & 0x7F;
    v >>= 7;
    if (v != 0) b |= 0x80;
    out.push_back(static_cast<char>(b));
  } while (v != 0);
}

namespace {

void put_bit_packed(std::span<const uint32_t> group8s, int width, std::string& out) {
  // group8s.size() is a multiple of 8; values LSB first, width bits each.
  uint64_t acc = 0;
  int bits = 0;
  for (uint32_t v : group8s) {
    acc |= static_cast<uint64_t>(v) << bits;
    bits += width;
    while (bits >= 8) {
      out.push_back(static_cast<char>(acc & 0xFF));
      acc >>= 8;
      bits -= 8;
    }
  }
  if (bits > 0) out.push_back(static_cast<char>(acc & 0xFF));  // only when 8·width % 8 ≠ 0: never
}

void flush_literals(std::vector<uint32_t>& lit, int width, std::string& out) {
  if (lit.empty()) return;
  while (lit.size() % 8 != 0) lit.push_back(0);
  put_uleb128((static_cast<uint64_t>(lit.size() / 8) << 1) | 1, out);
  put_bit_packed(lit, width, out);
  lit.clear();
}

}  // namespace

void rle_encode(std::span<const uint32_t> values, int width, std::string& out) {
  const std::size_t value_bytes = static_cast<std::size_t>((width + 7) / 8);
  std::vector<uint32_t> lit;
  std::size_t i = 0;
  while (i < values.size()) {
    std::size_t run = 1;
    while (i + run < values.size() && values[i + run] == values[i]) ++run;
    if (run >= 8) {
      // Literals go out in whole groups of 8: top the pending ones up from the run.
      while (!lit.empty() && lit.size() % 8 != 0 && run > 0) {
        lit.push_back(values[i]);
        ++i;
        --run;
      }
      if (run >= 8) {
        flush_literals(lit, width, out);
        put_uleb128(static_cast<uint64_t>(run) << 1, out);
        uint32_t v = values[i];
        for (std::size_t k = 0; k < value_bytes; ++k) {
          out.push_back(static_cast<char>(v & 0xFF));
          v >>= 8;
        }
        i += run;
        continue;
      }
    }
    for (std::size_t k = 0; k < run; ++k) lit.push_back(values[i + k]);
    i += run;
  }
  flush_literals(lit, width, out);
}

namespace {

uint64_t get_uleb128(const uint8_t*& p, const uint8_t* end) {
  uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (p >= end) throw DecodeError("RLE run header runs past the end of the data");
    const uint8_t b = *p++;
    v |= static_cast<uint64_t>(b & 0x7F) << shift;
    if ((b & 0x80) == 0) return v;
  }
  throw DecodeError("RLE run header longer than 10 bytes");
}

}  // namespace

void rle_decode(const uint8_t* data, std::size_t size, int width, std::size_t count,
                uint32_t max_value, std::vector<uint32_t>& out) {
  if (width < 0 || width > 32) throw DecodeError("bit width " + std::to_string(width) + " > 32");
  out.clear();
  out.reserve(count);
  const uint8_t* p = data;
  const uint8_t* end = data + size;
  const std::size_t value_bytes = static_cast<std::size_t>((width + 7) / 8);
  while (out.size() < count) {
    if (p >= end) {
      throw DecodeError("RLE data ends after " + std::to_string(out.size()) + " of " +
                        std::to_string(count) + " values");
    }
    const uint64_t header = get_uleb128(p, end);
    if ((header & 1) == 0) {
      const uint64_t run = header >> 1;
      if (run == 0) throw DecodeError("RLE run of length 0");
      if (static_cast<std::size_t>(end - p) < value_bytes) {
        throw DecodeError("RLE run value runs past the end of the data");
      }
      uint32_t v = 0;
      for (std::size_t k = 0; k < value_bytes; ++k) v |= static_cast<uint32_t>(p[k]) << (8 * k);
      p += value_bytes;
      if (v > max_value) {
        throw DecodeError("RLE value " + std::to_string(v) + " above its maximum " +
                          std::to_string(max_value));
      }
      const std::size_t n = static_cast<std::size_t>(std::min<uint64_t>(run, count - out.size()));
      out.insert(out.end(), n, v);
    } else {
      const uint64_t groups = header >> 1;
      if (groups == 0) throw DecodeError("bit-packed run of 0 groups");
      const uint64_t bytes = groups * static_cast<uint64_t>(width);
      if (bytes > static_cast<uint64_t>(end - p)) {
        throw DecodeError("bit-packed run of " + std::to_string(groups * 8) +
                          " values runs past the end of the data");
      }
      const uint64_t n = std::min<uint64_t>(groups * 8, count - out.size());
      uint64_t bitpos = 0;
      const uint32_t mask = width == 32 ? 0xFFFFFFFFu : ((1u << width) - 1u);
      for (uint64_t k = 0; k < n; ++k) {
        uint64_t acc = 0;
        const uint64_t byte0 = bitpos >> 3;
        const int shift = static_cast<int>(bitpos & 7);
        const uint64_t need = static_cast<uint64_t>((shift + width + 7) / 8);
        for (uint64_t b = 0; b < need; ++b) acc |= static_cast<uint64_t>(p[byte0 + b]) << (8 * b);
        const uint32_t v = static_cast<uint32_t>(acc >> shift) & mask;
        if (v > max_value) {
          throw DecodeError("bit-packed value " + std::to_string(v) + " above its maximum " +
                            std::to_string(max_value));
        }
        out.push_back(v);
        bitpos += static_cast<uint64_t>(width);
      }
      p += bytes;
    }
  }
}

void compress(Codec codec, std::string_view in, std::string& out, int zstd_level) {
  out.clear();
  switch (codec) {
    case Codec::kUncompressed:
      out.assign(in);
      return;
    case Codec::kSnappy:
      snappy::Compress(in.data(), in.size(), &out);
      return;
    case Codec::kGzip: {
      // RFC 1952 (gzip) framing, as the format defines GZIP.
      z_stream z{};
      if (deflateInit2(&z, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 16 + MAX_WBITS, 8,
                       Z_DEFAULT_STRATEGY) != Z_OK) {
        throw Error("gzip: deflateInit2 failed");
      }
      out.resize(deflateBound(&z, static_cast<uLong>(in.size())) + 32);
      z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
      z.avail_in = static_cast<uInt>(in.size());
      z.next_out = reinterpret_cast<Bytef*>(out.data());
      z.avail_out = static_cast<uInt>(out.size());
      const int rc = deflate(&z, Z_FINISH);
      out.resize(z.total_out);
      deflateEnd(&z);
      if (rc != Z_STREAM_END) throw Error("gzip: deflate did not finish");
      return;
    }
    case Codec::kZstd: {
      out.resize(ZSTD_compressBound(in.size()));
      const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), zstd_level);
      if (ZSTD_isError(n)) throw Error(std::string("zstd: ") + ZSTD_getErrorName(n));
      out.resize(n);
      return;
    }
  }
}

void decompress(Codec codec, const uint8_t* in, std::size_t size, std::size_t expected,
                std::vector<uint8_t>& out) {
  out.resize(expected);
  switch (codec) {
    case Codec::kUncompressed:
      if (size != expected) {
        throw DecodeError("uncompressed page of " + std::to_string(size) + " bytes, header says " +
                          std::to_string(expected));
      }
      std::copy_n(in, size, out.begin());
      return;
    case Codec::kSnappy: {
      std::size_t n = 0;
      const char* src = reinterpret_cast<const char*>(in);
      if (!snappy::GetUncompressedLength(src, size, &n) || n != expected ||
          !snappy::RawUncompress(src, size, reinterpret_cast<char*>(out.data()))) {
        throw DecodeError("snappy data does not decompress to the page's " +
                          std::to_string(expected) + " bytes");
      }
      return;
    }
    case Codec::kGzip: {
      z_stream z{};
      if (inflateInit2(&z, 32 + MAX_WBITS) != Z_OK) throw DecodeError("gzip: inflateInit2 failed");
      z.next_in = const_cast<Bytef*>(in);
      z.avail_in = static_cast<uInt>(size);
      z.next_out = out.data();
      z.avail_out = static_cast<uInt>(expected);
      const int rc = inflate(&z, Z_FINISH);
      const std::size_t n = z.total_out;
      inflateEnd(&z);
      if (rc != Z_STREAM_END || n != expected) {
        throw DecodeError("gzip data does not decompress to the page's " +
                          std::to_string(expected) + " bytes");
      }
      return;
    }
    case Codec::kZstd: {
      const std::size_t n = ZSTD_decompress(out.data(), out.size(), in, size);
      if (ZSTD_isError(n) || n != expected) {
        throw DecodeError("zstd data does not decompress to the page's " +
                          std::to_string(expected) + " bytes" +
                          (ZSTD_isError(n) ? std::string(" (") + ZSTD_getErrorName(n) + ")" : ""));
      }
      return;
    }
  }
}

}  // namespace openmaster::dataset::parquet::detail
