// Parquet reader: the footer at open, one column chunk per read_column (see parquet.hpp).

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "dataset/parquet.hpp"
#include "dataset/parquet_encoding.hpp"
#include "dataset/parquet_thrift.hpp"

namespace openmaster::dataset::parquet {

using detail::DecodeError;
namespace fmt = detail::fmt;

namespace {

std::optional<Type> type_of(int32_t t) {
  switch (t) {
    case fmt::Type::BOOLEAN:
      return Type::kBoolean;
    case fmt::Type::INT32:
      return Type::kInt32;
    case fmt::Type::INT64:
      return Type::kInt64;
    case fmt::Type::FLOAT:
      return Type::kFloat;
    case fmt::Type::DOUBLE:
      return Type::kDouble;
    case fmt::Type::BYTE_ARRAY:
      return Type::kByteArray;
    default:
      return std::nullopt;
  }
}

const char* format_type_name(int t) {
  static const char* names[] = {"BOOLEAN", "INT32",  "INT64",      "INT96",
                                "FLOAT",   "DOUBLE", "BYTE_ARRAY", "FIXED_LEN_BYTE_ARRAY"};
  return t >= 0 && t < 8 ? names[t] : "an unknown type";
}

std::string encoding_name(int e) {
  switch (e) {
    case 0:
      return "PLAIN";
    case 2:
      return "PLAIN_DICTIONARY";
    case 3:
      return "RLE";
    case 4:
      return "BIT_PACKED";
    case 5:
      return "DELTA_BINARY_PACKED";
    case 6:
      return "DELTA_LENGTH_BYTE_ARRAY";
    case 7:
      return "DELTA_BYTE_ARRAY";
    case 8:
      return "RLE_DICTIONARY";
    case 9:
      return "BYTE_STREAM_SPLIT";
    default:
      return "encoding " + std::to_string(e);
  }
}

std::string codec_label(int c) {
  static const char* names[] = {"UNCOMPRESSED", "SNAPPY", "GZIP", "LZO",
                                "BROTLI",       "LZ4",    "ZSTD", "LZ4_RAW"};
  return c >= 0 && c < 8 ? names[c] : "codec " + std::to_string(c);
}

std::size_t fixed_size(Type t) {
  switch (t) {
    case Type::kInt32:
    case Type::kFloat:
      return 4;
    case Type::kInt64:
    case Type::kDouble:
      return 8;
    default:
      return 0;
  }
}

template <typename T>
T load(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

// Decodes `count` PLAIN values of `type` from [p, p + n) onto the end of `out`.
void append_plain(Column& out, const uint8_t* p, std::size_t n, std::size_t count) {
  if (count == 0) return;  // (an empty page's data may be null)
  if (out.type == Type::kBoolean) {
    if ((count + 7) / 8 > n) throw DecodeError("PLAIN booleans run past the end of the page");
    for (std::size_t i = 0; i < count; ++i) out.b.push_back((p[i / 8] >> (i % 8)) & 1);
    return;
  }
  if (out.type == Type::kByteArray) {
    std::size_t pos = 0;
    for (std::size_t i = 0; i < count; ++i) {
      if (n - pos < 4) throw DecodeError("PLAIN byte array length runs past the end of the page");
      const uint32_t len = load<uint32_t>(p + pos);
      pos += 4;
      if (len > n - pos) throw DecodeError("PLAIN byte array runs past the end of the page");
      out.bytes.emplace_back(reinterpret_cast<const char*>(p + pos), len);
      pos += len;
    }
    return;
  }
  const std::size_t w = fixed_size(out.type);
  if (count > n / w) {
    throw DecodeError("PLAIN page holds " + std::to_string(n / w) + " values of " +
                      type_name(out.type) + ", " + std::to_string(count) + " expected");
  }
  auto bulk = [&](auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    const std::size_t at = v.size();
    v.resize(at + count);
    std::memcpy(v.data() + at, p, count * sizeof(T));
  };
  switch (out.type) {
    case Type::kInt32:
      bulk(out.i32);
      break;
    case Type::kInt64:
      bulk(out.i64);
      break;
    case Type::kFloat:
      bulk(out.f32);
      break;
    case Type::kDouble:
      bulk(out.f64);
      break;
    default:
      break;
  }
}

// out += dict[indices[k]] for every k.
void append_indexed(Column& out, const Column& dict, const std::vector<uint32_t>& indices) {
  auto take = [&](auto& dst, const auto& src) {
    dst.reserve(dst.size() + indices.size());
    for (uint32_t i : indices) dst.push_back(src[i]);
  };
  switch (out.type) {
    case Type::kBoolean:
      take(out.b, dict.b);
      break;
    case Type::kInt32:
      take(out.i32, dict.i32);
      break;
    case Type::kInt64:
      take(out.i64, dict.i64);
      break;
    case Type::kFloat:
      take(out.f32, dict.f32);
      break;
    case Type::kDouble:
      take(out.f64, dict.f64);
      break;
    case Type::kByteArray:
      take(out.bytes, dict.bytes);
      break;
  }
}

// dst gets src's value k (or a zero when k is npos).
void push_from(Column& dst, const Column& src, std::size_t k) {
  const bool zero = k == static_cast<std::size_t>(-1);
  switch (dst.type) {
    case Type::kBoolean:
      dst.b.push_back(zero ? 0 : src.b[k]);
      break;
    case Type::kInt32:
      dst.i32.push_back(zero ? 0 : src.i32[k]);
      break;
    case Type::kInt64:
      dst.i64.push_back(zero ? 0 : src.i64[k]);
      break;
    case Type::kFloat:
      dst.f32.push_back(zero ? 0.0F : src.f32[k]);
      break;
    case Type::kDouble:
      dst.f64.push_back(zero ? 0.0 : src.f64[k]);
      break;
    case Type::kByteArray:
      dst.bytes.push_back(zero ? std::string() : src.bytes[k]);
      break;
  }
}

void append_all(Column& dst, const Column& src) {
  auto cat = [](auto& d, const auto& s) { d.insert(d.end(), s.begin(), s.end()); };
  switch (dst.type) {
    case Type::kBoolean:
      cat(dst.b, src.b);
      break;
    case Type::kInt32:
      cat(dst.i32, src.i32);
      break;
    case Type::kInt64:
      cat(dst.i64, src.i64);
      break;
    case Type::kFloat:
      cat(dst.f32, src.f32);
      break;
    case Type::kDouble:
      cat(dst.f64, src.f64);
      break;
    case Type::kByteArray:
      cat(dst.bytes, src.bytes);
      break;
  }
}

Stats stats_of(const fmt::Statistics& s, Type type) {
  Stats out;
  if (s.__isset.null_count) out.null_count = s.null_count;
  const bool modern = s.__isset.min_value && s.__isset.max_value;
  const bool legacy = s.__isset.min && s.__isset.max;
  if (!modern && !legacy) return out;
  const std::string& mn = modern ? s.min_value : s.min;
  const std::string& mx = modern ? s.max_value : s.max;
  auto num = [&](const std::string& b, double& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(b.data());
    switch (type) {
      case Type::kBoolean:
        if (b.size() < 1) return false;
        v = p[0] & 1;
        return true;
      case Type::kInt32:
        if (b.size() != 4) return false;
        v = load<int32_t>(p);
        return true;
      case Type::kInt64:
        if (b.size() != 8) return false;
        v = static_cast<double>(load<int64_t>(p));
        return true;
      case Type::kFloat:
        if (b.size() != 4) return false;
        v = load<float>(p);
        return true;
      case Type::kDouble:
        if (b.size() != 8) return false;
        v = load<double>(p);
        return true;
      case Type::kByteArray:
        return true;
    }
    return false;
  };
  out.min_bytes = mn;
  out.max_bytes = mx;
  out.has_min_max = num(mn, out.min) && num(mx, out.max);
  return out;
}

// A data page's `present` values in `encoding` (PLAIN, dictionary indices into `dict`, RLE
// booleans) into `vals`.
void decode_values(int encoding, const uint8_t* vp, std::size_t vn, std::size_t present,
                   const Column* dict, Column& vals, std::vector<uint32_t>& indices) {
  if (encoding == fmt::Encoding::PLAIN) {
    append_plain(vals, vp, vn, present);
  } else if (encoding == fmt::Encoding::RLE_DICTIONARY ||
             encoding == fmt::Encoding::PLAIN_DICTIONARY) {
    if (dict == nullptr) throw DecodeError("dictionary-encoded page without a dictionary page");
    if (present > 0) {
      if (vn < 1) throw DecodeError("no bit width for the dictionary indices");
      const uint32_t dsize = static_cast<uint32_t>(dict->values());
      if (dsize == 0) throw DecodeError("indices into an empty dictionary");
      detail::rle_decode(vp + 1, vn - 1, vp[0], present, dsize - 1, indices);
      append_indexed(vals, *dict, indices);
    }
  } else if (encoding == fmt::Encoding::RLE && vals.type == Type::kBoolean) {
    if (vn < 4) throw DecodeError("RLE booleans without their length");
    const uint32_t len = load<uint32_t>(vp);
    if (len > vn - 4) throw DecodeError("RLE booleans run past the page");
    detail::rle_decode(vp + 4, len, 1, present, 1, indices);
    for (uint32_t v : indices) vals.b.push_back(static_cast<uint8_t>(v));
  } else {
    throw DecodeError("values in " + encoding_name(encoding) +
                      " (PLAIN, RLE_DICTIONARY, PLAIN_DICTIONARY supported)");
  }
}

// The null masks of a chunk being read, made only once a null appears.
struct Nulls {
  bool any_row_null = false, any_element_null = false;
  std::vector<uint8_t> row_valid, element_valid;
};

// The rows a data page's levels and values make, appended to `out`.
void place_rows(const ColumnInfo& info, const std::vector<uint32_t>& reps,
                const std::vector<uint32_t>& defs, std::size_t n, std::size_t present,
                const Column& vals, Column& out, Nulls& a) {
  if (!info.spec.list) {
    if (present == n) {
      append_all(out, vals);
      if (a.any_row_null) a.row_valid.insert(a.row_valid.end(), n, 1);
    } else {
      if (!a.any_row_null) {
        a.row_valid.assign(out.values(), 1);
        a.any_row_null = true;
      }
      std::size_t k = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const bool here = defs[i] == static_cast<uint32_t>(info.max_definition);
        push_from(out, vals, here ? k++ : static_cast<std::size_t>(-1));
        a.row_valid.push_back(here ? 1 : 0);
      }
    }
  } else {
    if (!reps.empty() && reps[0] != 0 && out.offsets.empty()) {
      throw DecodeError("the first value continues a row");
    }
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const uint32_t d = defs.empty() ? static_cast<uint32_t>(info.max_definition) : defs[i];
      if (reps.empty() || reps[i] == 0) {
        out.offsets.push_back(static_cast<int64_t>(out.values()));
        const bool row_null =
            info.spec.optional && d < static_cast<uint32_t>(info.list_definition - 1);
        if (row_null && !a.any_row_null) {
          a.row_valid.assign(out.offsets.size() - 1, 1);
          a.any_row_null = true;
        }
        if (a.any_row_null) a.row_valid.push_back(row_null ? 0 : 1);
      }
      if (d == static_cast<uint32_t>(info.max_definition)) {
        push_from(out, vals, k++);
        if (a.any_element_null) a.element_valid.push_back(1);
      } else if (info.element_optional && d == static_cast<uint32_t>(info.list_definition)) {
        if (!a.any_element_null) {
          a.element_valid.assign(out.values(), 1);
          a.any_element_null = true;
        }
        push_from(out, vals, static_cast<std::size_t>(-1));
        a.element_valid.push_back(0);
      }
    }
  }
}

// One data page (v1 or v2) of a chunk: its repetition and definition levels into reps and defs,
// and where its values' bytes are (in `page`, decompressed, or in `data` for an uncompressed v2).
struct DataPage {
  std::size_t n = 0;  // levels (values including nulls)
  int encoding = 0;   // of the values
  const uint8_t* values = nullptr;
  std::size_t values_size = 0;
};

DataPage read_data_page(const fmt::PageHeader& h, const ColumnInfo& info, Codec codec,
                        const uint8_t* data, std::size_t csize, std::size_t usize, int rep_width,
                        int def_width, std::vector<uint8_t>& page, std::vector<uint32_t>& reps,
                        std::vector<uint32_t>& defs) {
  DataPage out;
  reps.clear();
  defs.clear();
  if (h.type == fmt::PageType::DATA_PAGE) {
    if (!h.__isset.data_page_header) throw DecodeError("no data page header");
    const auto& dh = h.data_page_header;
    if (dh.num_values < 0) throw DecodeError("negative value count");
    const auto n = static_cast<std::size_t>(dh.num_values);
    out.n = n;
    out.encoding = dh.encoding;
    detail::decompress(codec, data, csize, usize, page);
    std::size_t p = 0;
    auto levels_v1 = [&](int width, int max, int enc, std::vector<uint32_t>& dst,
                         const char* what) {
      if (width == 0) return;
      if (enc != fmt::Encoding::RLE) {
        throw DecodeError(std::string(what) + " levels in " + encoding_name(enc) +
                          " (RLE expected)");
      }
      if (page.size() - p < 4) throw DecodeError(std::string(what) + " levels cut off");
      const uint32_t len = load<uint32_t>(page.data() + p);
      p += 4;
      if (len > page.size() - p) {
        throw DecodeError(std::string(what) + " levels of " + std::to_string(len) +
                          " bytes run past the page");
      }
      detail::rle_decode(page.data() + p, len, width, n, static_cast<uint32_t>(max), dst);
      p += len;
    };
    levels_v1(rep_width, info.max_repetition, dh.repetition_level_encoding, reps, "repetition");
    levels_v1(def_width, info.max_definition, dh.definition_level_encoding, defs, "definition");
    out.values = page.data() + p;
    out.values_size = page.size() - p;
    return out;
  }
  if (!h.__isset.data_page_header_v2) throw DecodeError("no data page v2 header");
  const auto& dh = h.data_page_header_v2;
  if (dh.num_values < 0 || dh.repetition_levels_byte_length < 0 ||
      dh.definition_levels_byte_length < 0) {
    throw DecodeError("negative count or level length");
  }
  const auto n = static_cast<std::size_t>(dh.num_values);
  out.n = n;
  out.encoding = dh.encoding;
  const auto rl = static_cast<std::size_t>(dh.repetition_levels_byte_length);
  const auto dl = static_cast<std::size_t>(dh.definition_levels_byte_length);
  if (rl + dl > csize || rl + dl > usize) {
    throw DecodeError("levels of " + std::to_string(rl + dl) + " bytes exceed the page");
  }
  if (rep_width > 0) {
    detail::rle_decode(data, rl, rep_width, n, static_cast<uint32_t>(info.max_repetition), reps);
  }
  if (def_width > 0) {
    detail::rle_decode(data + rl, dl, def_width, n, static_cast<uint32_t>(info.max_definition),
                       defs);
  }
  const bool compressed = !dh.__isset.is_compressed || dh.is_compressed;
  detail::decompress(compressed ? codec : Codec::kUncompressed, data + rl + dl, csize - rl - dl,
                     usize - rl - dl, page);
  out.values = page.data();
  out.values_size = page.size();
  return out;
}

}  // namespace

struct Reader::Impl {
  std::string name;
  int fd = -1;
  std::vector<uint8_t> mem;  // from_bytes
  uint64_t size = 0;
  fmt::FileMetaData meta;
  std::vector<ColumnInfo> columns;
  std::vector<RowGroupInfo> row_groups;
  std::map<std::string, std::string> kv;

  ~Impl() {
    if (fd >= 0) ::close(fd);
  }

  [[nodiscard]] std::string where() const { return "parquet " + name; }

  void read_at(uint64_t offset, std::size_t n, std::vector<uint8_t>& out) const {
    if (offset > size || n > size - offset) {
      throw Error(where() + ": " + std::to_string(n) + " bytes at offset " +
                  std::to_string(offset) + " lie past the end of the file (" +
                  std::to_string(size) + " bytes)");
    }
    out.resize(n);
    if (fd < 0) {
      std::copy_n(mem.begin() + static_cast<std::ptrdiff_t>(offset), n, out.begin());
      return;
    }
    std::size_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd, out.data() + done, n - done, static_cast<off_t>(offset + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        throw Error(
            where() + ": cannot read " + std::to_string(n) + " bytes at offset " +
            std::to_string(offset) +
            (r < 0 ? std::string(": ") + std::strerror(errno) : std::string(": end of file")));
      }
      done += static_cast<std::size_t>(r);
    }
  }

  void load_footer();
  void resolve_schema();
  void check_row_groups();
  Column read_chunk(int rg, int column) const;
};

void Reader::Impl::load_footer() {
  if (size < 12) {
    throw Error(where() + ": " + std::to_string(size) + " bytes, too short for a Parquet file");
  }
  std::vector<uint8_t> b;
  read_at(0, 4, b);
  if (std::memcmp(b.data(), "PAR1", 4) != 0) {
    throw Error(where() + ": not a Parquet file (no PAR1 at the start)");
  }
  read_at(size - 8, 8, b);
  if (std::memcmp(b.data() + 4, "PAR1", 4) != 0) {
    throw Error(where() + ": no PAR1 at the end: truncated or not a Parquet file");
  }
  const uint32_t footer = load<uint32_t>(b.data());
  if (footer == 0 || footer > size - 12) {
    throw Error(where() + ": footer length " + std::to_string(footer) +
                " does not fit in the file (" + std::to_string(size) + " bytes): truncated?");
  }
  read_at(size - 8 - footer, footer, b);
  try {
    (void)detail::thrift_read(b.data(), b.size(), meta);
  } catch (const DecodeError& e) {
    throw Error(where() + ": footer (" + std::to_string(footer) + " bytes at offset " +
                std::to_string(size - 8 - footer) + "): " + e.what());
  }
  if (meta.num_rows < 0) throw Error(where() + ": negative row count in the footer");
  if (meta.__isset.key_value_metadata) {
    for (const auto& k : meta.key_value_metadata) kv[k.key] = k.value;
  }
}

void Reader::Impl::resolve_schema() {
  const auto& s = meta.schema;
  if (s.empty()) throw Error(where() + ": empty schema");
  const int top = s[0].__isset.num_children ? s[0].num_children : 0;
  std::size_t i = 1;
  auto element = [&](std::size_t k) -> const fmt::SchemaElement& {
    if (k >= s.size()) {
      throw Error(where() + ": schema ends inside a group (element " + std::to_string(k) + " of " +
                  std::to_string(s.size()) + ")");
    }
    return s[k];
  };
  auto is_group = [](const fmt::SchemaElement& e) {
    return e.__isset.num_children && e.num_children > 0;
  };
  auto rep = [](const fmt::SchemaElement& e) {
    return e.__isset.repetition_type ? e.repetition_type : fmt::FieldRepetitionType::REQUIRED;
  };
  auto leaf_type = [&](const fmt::SchemaElement& e, const std::string& col) {
    if (!e.__isset.type) throw Error(where() + ": column '" + col + "': leaf without a type");
    const auto t = type_of(e.type);
    if (!t) {
      throw Error(where() + ": column '" + col + "': physical type " + format_type_name(e.type) +
                  " not supported");
    }
    return *t;
  };
  auto is_string = [](const fmt::SchemaElement& e) {
    return (e.__isset.converted_type && e.converted_type == fmt::ConvertedType::UTF8) ||
           (e.__isset.logicalType && e.logicalType.__isset.STRING);
  };
  for (int c = 0; c < top; ++c) {
    const fmt::SchemaElement& e = element(i);
    ColumnInfo info;
    info.spec.name = e.name;
    info.path = {e.name};
    ++i;
    const bool optional = rep(e) == fmt::FieldRepetitionType::OPTIONAL;
    if (!is_group(e)) {
      info.spec.type = leaf_type(e, e.name);
      info.spec.string = is_string(e);
      if (rep(e) == fmt::FieldRepetitionType::REPEATED) {  // legacy: a repeated primitive
        info.spec.list = true;
        info.max_definition = 1;
        info.max_repetition = 1;
        info.list_definition = 1;
      } else {
        info.spec.optional = optional;
        info.max_definition = optional ? 1 : 0;
      }
      columns.push_back(std::move(info));
      continue;
    }
    // A group: a list (`name (LIST)` with one repeated child) or something this reader does not
    // take apart.
    const bool list_annotated =
        (e.__isset.converted_type && e.converted_type == fmt::ConvertedType::LIST) ||
        (e.__isset.logicalType && e.logicalType.__isset.LIST);
    const fmt::SchemaElement& r = element(i);
    if (!list_annotated || e.num_children != 1 || rep(r) != fmt::FieldRepetitionType::REPEATED) {
      throw Error(where() + ": column '" + e.name +
                  "': a group that is not a single-level list (maps, structs and nested lists "
                  "are not supported)");
    }
    ++i;
    info.spec.list = true;
    info.spec.optional = optional;
    info.path.push_back(r.name);
    const int list_def = optional ? 1 : 0;
    info.list_definition = list_def + 1;
    info.max_repetition = 1;
    if (!is_group(r)) {  // 2-level: the repeated child is the element
      info.spec.type = leaf_type(r, e.name);
      info.spec.string = is_string(r);
      info.max_definition = info.list_definition;
    } else {
      if (r.num_children != 1) {
        throw Error(where() + ": column '" + e.name + "': list elements that are structs");
      }
      const fmt::SchemaElement& el = element(i);
      ++i;
      if (is_group(el)) {
        throw Error(where() + ": column '" + e.name + "': nested lists are not supported");
      }
      if (rep(el) == fmt::FieldRepetitionType::REPEATED) {
        throw Error(where() + ": column '" + e.name + "': a repeated list element");
      }
      info.path.push_back(el.name);
      info.spec.type = leaf_type(el, e.name);
      info.spec.string = is_string(el);
      info.element_optional = rep(el) == fmt::FieldRepetitionType::OPTIONAL;
      info.max_definition = info.list_definition + (info.element_optional ? 1 : 0);
    }
    columns.push_back(std::move(info));
  }
  if (i != s.size()) {
    throw Error(where() + ": the schema has " + std::to_string(s.size()) +
                " elements, its root's children take " + std::to_string(i));
  }
}

void Reader::Impl::check_row_groups() {
  int64_t rows = 0;
  for (std::size_t g = 0; g < meta.row_groups.size(); ++g) {
    const fmt::RowGroup& rg = meta.row_groups[g];
    const std::string at = where() + ": row group " + std::to_string(g);
    if (rg.columns.size() != columns.size()) {
      throw Error(at + ": " + std::to_string(rg.columns.size()) +
                  " column chunks, the schema has " + std::to_string(columns.size()) + " columns");
    }
    if (rg.num_rows < 0) throw Error(at + ": negative row count");
    rows += rg.num_rows;
    RowGroupInfo info;
    info.num_rows = rg.num_rows;
    for (std::size_t c = 0; c < columns.size(); ++c) {
      const std::string col = at + ", column '" + columns[c].spec.name + "'";
      const fmt::ColumnChunk& ch = rg.columns[c];
      if (!ch.__isset.meta_data) throw Error(col + ": no column metadata (in another file?)");
      const fmt::ColumnMetaData& m = ch.meta_data;
      if (type_of(m.type) != columns[c].spec.type) {
        throw Error(col + ": the chunk's type is " + format_type_name(m.type) + ", the schema's " +
                    type_name(columns[c].spec.type));
      }
      if (m.path_in_schema != columns[c].path) {
        throw Error(col + ": the chunk's path is not the schema's");
      }
      ColumnChunkInfo ci;
      switch (m.codec) {
        case fmt::CompressionCodec::UNCOMPRESSED:
          ci.codec = Codec::kUncompressed;
          break;
        case fmt::CompressionCodec::SNAPPY:
          ci.codec = Codec::kSnappy;
          break;
        case fmt::CompressionCodec::GZIP:
          ci.codec = Codec::kGzip;
          break;
        case fmt::CompressionCodec::ZSTD:
          ci.codec = Codec::kZstd;
          break;
        default:
          throw Error(col + ": codec " + codec_label(m.codec) +
                      " not supported (UNCOMPRESSED, SNAPPY, GZIP, ZSTD)");
      }
      for (auto e : m.encodings) ci.encodings.push_back(encoding_name(e));
      if (m.num_values < 0 || m.total_compressed_size < 0 || m.data_page_offset < 0) {
        throw Error(col + ": negative value count, size or offset");
      }
      ci.num_values = m.num_values;
      ci.compressed_bytes = m.total_compressed_size;
      ci.uncompressed_bytes = m.total_uncompressed_size;
      ci.dictionary = m.__isset.dictionary_page_offset && m.dictionary_page_offset > 0;
      if (m.__isset.statistics) ci.stats = stats_of(m.statistics, columns[c].spec.type);
      info.columns.push_back(std::move(ci));
    }
    row_groups.push_back(std::move(info));
  }
  if (rows != meta.num_rows) {
    throw Error(where() + ": the row groups hold " + std::to_string(rows) +
                " rows, the footer says " + std::to_string(meta.num_rows));
  }
}

Column Reader::Impl::read_chunk(int rg, int column) const {
  const ColumnInfo& info = columns[static_cast<std::size_t>(column)];
  const fmt::ColumnMetaData& m = meta.row_groups[static_cast<std::size_t>(rg)]
                                     .columns[static_cast<std::size_t>(column)]
                                     .meta_data;
  const Codec codec =
      row_groups[static_cast<std::size_t>(rg)].columns[static_cast<std::size_t>(column)].codec;
  const int64_t rows = row_groups[static_cast<std::size_t>(rg)].num_rows;
  const std::string at =
      where() + ": row group " + std::to_string(rg) + ", column '" + info.spec.name + "'";
  uint64_t start = static_cast<uint64_t>(m.data_page_offset);
  if (m.__isset.dictionary_page_offset && m.dictionary_page_offset > 0 &&
      static_cast<uint64_t>(m.dictionary_page_offset) < start) {
    start = static_cast<uint64_t>(m.dictionary_page_offset);
  }
  std::vector<uint8_t> chunk;
  try {
    read_at(start, static_cast<std::size_t>(m.total_compressed_size), chunk);
  } catch (const Error& e) {
    throw Error(at + ": " + e.what());
  }

  Column out = make_column(info.spec.type, info.spec.list);
  if (info.spec.list) out.offsets.clear();
  Column dict = make_column(info.spec.type);
  bool have_dict = false;
  Column vals = make_column(info.spec.type);
  std::vector<uint8_t> page;
  std::vector<uint32_t> reps, defs, indices;
  const int rep_width = detail::bit_width(static_cast<uint32_t>(info.max_repetition));
  const int def_width = detail::bit_width(static_cast<uint32_t>(info.max_definition));
  Nulls nulls;

  int64_t levels = 0;
  std::size_t pos = 0;
  int page_no = 0;
  while (levels < m.num_values) {
    const std::string pat =
        at + ", page " + std::to_string(page_no) + " (offset " + std::to_string(start + pos) + ")";
    if (pos >= chunk.size()) {
      throw Error(at + ": the chunk ends after " + std::to_string(levels) + " of " +
                  std::to_string(m.num_values) + " values");
    }
    try {
      fmt::PageHeader h;
      pos += detail::thrift_read(chunk.data() + pos, chunk.size() - pos, h);
      if (h.compressed_page_size < 0 || h.uncompressed_page_size < 0 ||
          static_cast<std::size_t>(h.compressed_page_size) > chunk.size() - pos) {
        throw DecodeError("page size " + std::to_string(h.compressed_page_size) +
                          " does not fit in the chunk");
      }
      const uint8_t* data = chunk.data() + pos;
      const auto csize = static_cast<std::size_t>(h.compressed_page_size);
      const auto usize = static_cast<std::size_t>(h.uncompressed_page_size);
      pos += csize;
      ++page_no;
      if (usize > (std::size_t{1} << 30)) throw DecodeError("page larger than 1 GiB");

      if (h.type == fmt::PageType::DICTIONARY_PAGE) {
        if (!h.__isset.dictionary_page_header) throw DecodeError("no dictionary page header");
        const auto& dh = h.dictionary_page_header;
        if (dh.encoding != fmt::Encoding::PLAIN && dh.encoding != fmt::Encoding::PLAIN_DICTIONARY) {
          throw DecodeError("dictionary page in " + encoding_name(dh.encoding));
        }
        if (have_dict) throw DecodeError("a second dictionary page");
        if (dh.num_values < 0) throw DecodeError("negative dictionary size");
        detail::decompress(codec, data, csize, usize, page);
        append_plain(dict, page.data(), page.size(), static_cast<std::size_t>(dh.num_values));
        have_dict = true;
        continue;
      }
      if (h.type == fmt::PageType::INDEX_PAGE) continue;
      if (h.type != fmt::PageType::DATA_PAGE && h.type != fmt::PageType::DATA_PAGE_V2) {
        throw DecodeError("unknown page type " + std::to_string(h.type));
      }

      // Levels, then the values' bytes.
      const DataPage dp = read_data_page(h, info, codec, data, csize, usize, rep_width, def_width,
                                         page, reps, defs);
      const std::size_t n = dp.n;
      if (static_cast<int64_t>(n) > m.num_values - levels) {
        throw DecodeError("the page holds more values than the chunk");
      }

      std::size_t present = n;
      if (def_width > 0) {
        present = static_cast<std::size_t>(
            std::count(defs.begin(), defs.end(), static_cast<uint32_t>(info.max_definition)));
      }
      vals = make_column(info.spec.type);
      decode_values(dp.encoding, dp.values, dp.values_size, present, have_dict ? &dict : nullptr,
                    vals, indices);

      place_rows(info, reps, defs, n, present, vals, out, nulls);
      levels += static_cast<int64_t>(n);
    } catch (const DecodeError& e) {
      throw Error(pat + ": " + e.what());
    }
  }
  if (info.spec.list) out.offsets.push_back(static_cast<int64_t>(out.values()));
  if (static_cast<int64_t>(out.rows()) != rows) {
    throw Error(at + ": " + std::to_string(out.rows()) + " rows decoded, the row group has " +
                std::to_string(rows));
  }
  out.row_valid = std::move(nulls.row_valid);
  out.element_valid = std::move(nulls.element_valid);
  return out;
}

Reader::Reader(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;
Reader::~Reader() = default;

Reader Reader::open(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  impl->name = path;
  impl->fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (impl->fd < 0) throw Error("parquet " + path + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(impl->fd, &st) != 0) {
    throw Error("parquet " + path + ": cannot stat: " + std::strerror(errno));
  }
  impl->size = static_cast<uint64_t>(st.st_size);
  impl->load_footer();
  impl->resolve_schema();
  impl->check_row_groups();
  return Reader(std::move(impl));
}

Reader Reader::from_bytes(std::vector<uint8_t> bytes, std::string name) {
  auto impl = std::make_unique<Impl>();
  impl->name = std::move(name);
  impl->mem = std::move(bytes);
  impl->size = impl->mem.size();
  impl->load_footer();
  impl->resolve_schema();
  impl->check_row_groups();
  return Reader(std::move(impl));
}

const std::string& Reader::name() const noexcept { return impl_->name; }
int64_t Reader::num_rows() const noexcept { return impl_->meta.num_rows; }
int Reader::num_row_groups() const noexcept { return static_cast<int>(impl_->row_groups.size()); }
const RowGroupInfo& Reader::row_group(int rg) const {
  if (rg < 0 || rg >= num_row_groups()) {
    throw Error(impl_->where() + ": no row group " + std::to_string(rg));
  }
  return impl_->row_groups[static_cast<std::size_t>(rg)];
}
const std::vector<ColumnInfo>& Reader::columns() const noexcept { return impl_->columns; }
std::optional<int> Reader::find(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < impl_->columns.size(); ++i) {
    if (impl_->columns[i].spec.name == name) return static_cast<int>(i);
  }
  return std::nullopt;
}
const std::map<std::string, std::string>& Reader::key_value_metadata() const noexcept {
  return impl_->kv;
}
const std::string& Reader::created_by() const noexcept { return impl_->meta.created_by; }

Column Reader::read_column(int rg, int column) const {
  (void)row_group(rg);
  if (column < 0 || static_cast<std::size_t>(column) >= impl_->columns.size()) {
    throw Error(impl_->where() + ": no column " + std::to_string(column));
  }
  return impl_->read_chunk(rg, column);
}

Column Reader::read_column(int column) const {
  if (column < 0 || static_cast<std::size_t>(column) >= impl_->columns.size()) {
    throw Error(impl_->where() + ": no column " + std::to_string(column));
  }
  const ColumnInfo& info = impl_->columns[static_cast<std::size_t>(column)];
  Column all = make_column(info.spec.type, info.spec.list);
  bool row_nulls = false, element_nulls = false;
  for (int g = 0; g < num_row_groups(); ++g) {
    Column c = impl_->read_chunk(g, column);
    const std::size_t rows_before = all.rows(), values_before = all.values();
    if ((!c.row_valid.empty()) && !row_nulls) {
      all.row_valid.assign(rows_before, 1);
      row_nulls = true;
    }
    if ((!c.element_valid.empty()) && !element_nulls) {
      all.element_valid.assign(values_before, 1);
      element_nulls = true;
    }
    if (row_nulls) {
      if (c.row_valid.empty()) c.row_valid.assign(c.rows(), 1);
      all.row_valid.insert(all.row_valid.end(), c.row_valid.begin(), c.row_valid.end());
    }
    if (element_nulls) {
      if (c.element_valid.empty()) c.element_valid.assign(c.values(), 1);
      all.element_valid.insert(all.element_valid.end(), c.element_valid.begin(),
                               c.element_valid.end());
    }
    if (info.spec.list) {
      for (std::size_t r = 1; r < c.offsets.size(); ++r) {
        all.offsets.push_back(c.offsets[r] + static_cast<int64_t>(values_before));
      }
    }
    append_all(all, c);
  }
  return all;
}

}  // namespace openmaster::dataset::parquet
