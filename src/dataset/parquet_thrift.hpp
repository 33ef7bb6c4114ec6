// Thrift compact protocol for Parquet's metadata structures (internal to src/dataset): the
// generated parquet_types.h (from parquet.thrift) read from and written to byte buffers.
#pragma once

#include <thrift/protocol/TCompactProtocol.h>
#include <thrift/transport/TBufferTransports.h>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "dataset/parquet_encoding.hpp"
#include "parquet_types.h"

namespace openmaster::dataset::parquet::detail {

namespace fmt = ::openmaster::dataset::format;

// Strings and lists in metadata are bounded by what a dataset needs; a corrupt length beyond
// them is an error, not an allocation.
inline constexpr int32_t kThriftStringLimit = 64 << 20;
inline constexpr int32_t kThriftContainerLimit = 1 << 20;

// Reads a T from [data, data + size); returns the bytes it took. Throws DecodeError.
template <typename T>
std::size_t thrift_read(const uint8_t* data, std::size_t size, T& out) {
  using apache::thrift::protocol::TCompactProtocolT;
  using apache::thrift::transport::TMemoryBuffer;
  if (size > UINT32_MAX) size = UINT32_MAX;
  try {
    auto config = std::make_shared<apache::thrift::TConfiguration>(
        static_cast<int>(std::min<std::size_t>(size, INT32_MAX)), 16384, 64);
    auto buf = std::make_shared<TMemoryBuffer>(
        const_cast<uint8_t*>(data), static_cast<uint32_t>(size), TMemoryBuffer::OBSERVE, config);
    TCompactProtocolT<TMemoryBuffer> proto(buf, kThriftStringLimit, kThriftContainerLimit);
    out.read(&proto);
    return size - buf->available_read();
  } catch (const apache::thrift::TException& e) {
    throw DecodeError(std::string("bad Thrift metadata: ") + e.what());
  }
}

template <typename T>
void thrift_write(const T& in, std::string& out) {
  using apache::thrift::protocol::TCompactProtocolT;
  using apache::thrift::transport::TMemoryBuffer;
  auto buf = std::make_shared<TMemoryBuffer>();
  TCompactProtocolT<TMemoryBuffer> proto(buf);
  in.write(&proto);
  out.append(buf->getBufferAsString());
}

}  // namespace openmaster::dataset::parquet::detail
