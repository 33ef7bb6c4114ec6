#include "dataset/parquet.hpp"

namespace openmaster::dataset::parquet {

const char* type_name(Type t) noexcept {
  switch (t) {
    case Type::kBoolean:
      return "BOOLEAN";
    case Type::kInt32:
      return "INT32";
    case Type::kInt64:
      return "INT64";
    case Type::kFloat:
      return "FLOAT";
    case Type::kDouble:
      return "DOUBLE";
    case Type::kByteArray:
      return "BYTE_ARRAY";
  }
  return "?";
}

const char* codec_name(Codec c) noexcept {
  switch (c) {
    case Codec::kUncompressed:
      return "UNCOMPRESSED";
    case Codec::kSnappy:
      return "SNAPPY";
    case Codec::kGzip:
      return "GZIP";
    case Codec::kZstd:
      return "ZSTD";
  }
  return "?";
}

std::size_t Column::values() const noexcept {
  switch (type) {
    case Type::kBoolean:
      return b.size();
    case Type::kInt32:
      return i32.size();
    case Type::kInt64:
      return i64.size();
    case Type::kFloat:
      return f32.size();
    case Type::kDouble:
      return f64.size();
    case Type::kByteArray:
      return bytes.size();
  }
  return 0;
}

std::size_t Column::rows() const noexcept {
  if (list) return offsets.empty() ? 0 : offsets.size() - 1;
  return values();
}

Column make_column(Type type, bool list) {
  Column c;
  c.type = type;
  c.list = list;
  if (list) c.offsets.push_back(0);
  return c;
}

void append_row(Column& c, std::span<const float> list_values) {
  c.f32.insert(c.f32.end(), list_values.begin(), list_values.end());
  c.offsets.push_back(static_cast<int64_t>(c.f32.size()));
}

void append_row(Column& c, std::span<const double> list_values) {
  c.f64.insert(c.f64.end(), list_values.begin(), list_values.end());
  c.offsets.push_back(static_cast<int64_t>(c.f64.size()));
}

}  // namespace openmaster::dataset::parquet
