// Parquet writer: row group by row group, footer at finish (see parquet.hpp).

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <unordered_map>

#include "dataset/parquet.hpp"
#include "dataset/parquet_encoding.hpp"
#include "dataset/parquet_thrift.hpp"

namespace openmaster::dataset::parquet {

namespace fmt = detail::fmt;

namespace {

fmt::Type::type format_type(Type t) {
  switch (t) {
    case Type::kBoolean:
      return fmt::Type::BOOLEAN;
    case Type::kInt32:
      return fmt::Type::INT32;
    case Type::kInt64:
      return fmt::Type::INT64;
    case Type::kFloat:
      return fmt::Type::FLOAT;
    case Type::kDouble:
      return fmt::Type::DOUBLE;
    case Type::kByteArray:
      return fmt::Type::BYTE_ARRAY;
  }
  return fmt::Type::INT64;
}

fmt::CompressionCodec::type format_codec(Codec c) {
  switch (c) {
    case Codec::kUncompressed:
      return fmt::CompressionCodec::UNCOMPRESSED;
    case Codec::kSnappy:
      return fmt::CompressionCodec::SNAPPY;
    case Codec::kGzip:
      return fmt::CompressionCodec::GZIP;
    case Codec::kZstd:
      return fmt::CompressionCodec::ZSTD;
  }
  return fmt::CompressionCodec::UNCOMPRESSED;
}

// Value k of a column as the bytes PLAIN writes (BYTE_ARRAY: with its 4-byte length).
void put_plain(const Column& c, std::size_t k, std::string& out) {
  switch (c.type) {
    case Type::kBoolean:
      break;  // bit-packed by the caller
    case Type::kInt32:
      detail::put_le(c.i32[k], out);
      break;
    case Type::kInt64:
      detail::put_le(c.i64[k], out);
      break;
    case Type::kFloat:
      detail::put_le(c.f32[k], out);
      break;
    case Type::kDouble:
      detail::put_le(c.f64[k], out);
      break;
    case Type::kByteArray:
      detail::put_le(static_cast<uint32_t>(c.bytes[k].size()), out);
      out.append(c.bytes[k]);
      break;
  }
}

void put_plain_run(const Column& c, std::span<const std::size_t> ks, std::string& out) {
  if (c.type == Type::kBoolean) {
    std::size_t at = out.size();
    out.append((ks.size() + 7) / 8, '\0');
    for (std::size_t i = 0; i < ks.size(); ++i) {
      if (c.b[ks[i]] != 0) out[at + i / 8] = static_cast<char>(out[at + i / 8] | (1 << (i % 8)));
    }
    return;
  }
  for (std::size_t k : ks) put_plain(c, k, out);
}

// The key a value is looked up by in the dictionary (its bits; the bytes for strings).
std::string key_of(const Column& c, std::size_t k) {
  std::string s;
  if (c.type == Type::kByteArray) return c.bytes[k];
  put_plain(c, k, s);
  if (c.type == Type::kBoolean) s.push_back(static_cast<char>(c.b[k]));
  return s;
}

// Min / max over the values at ks in the format's order (signed; floats ignoring NaN; strings
// as unsigned bytes). False when there is none to compare.
bool min_max(const Column& c, std::span<const std::size_t> ks, std::string& mn, std::string& mx) {
  if (ks.empty()) return false;
  auto numeric = [&](const auto& v) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    bool any = false;
    T lo{}, hi{};
    for (std::size_t k : ks) {
      const T x = v[k];
      if constexpr (std::is_floating_point_v<T>) {
        if (std::isnan(x)) continue;
      }
      if (!any) {
        lo = hi = x;
        any = true;
      } else {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    }
    if (!any) return false;
    if constexpr (std::is_floating_point_v<T>) {
      // The format's rule for zeros: min -0.0, max +0.0.
      if (lo == T(0)) lo = -T(0);
      if (hi == T(0)) hi = T(0);
    }
    mn.clear();
    mx.clear();
    detail::put_le(lo, mn);
    detail::put_le(hi, mx);
    return true;
  };
  switch (c.type) {
    case Type::kBoolean: {
      uint8_t lo = 1, hi = 0;
      for (std::size_t k : ks) {
        lo = std::min(lo, c.b[k]);
        hi = std::max(hi, c.b[k]);
      }
      mn.assign(1, static_cast<char>(lo));
      mx.assign(1, static_cast<char>(hi));
      return true;
    }
    case Type::kInt32:
      return numeric(c.i32);
    case Type::kInt64:
      return numeric(c.i64);
    case Type::kFloat:
      return numeric(c.f32);
    case Type::kDouble:
      return numeric(c.f64);
    case Type::kByteArray: {
      auto less = [](const std::string& a, const std::string& b) {
        return std::lexicographical_compare(
            a.begin(), a.end(), b.begin(), b.end(),
            [](char x, char y) { return static_cast<uint8_t>(x) < static_cast<uint8_t>(y); });
      };
      const std::string* lo = &c.bytes[ks[0]];
      const std::string* hi = lo;
      for (std::size_t k : ks) {
        if (less(c.bytes[k], *lo)) lo = &c.bytes[k];
        if (less(*hi, c.bytes[k])) hi = &c.bytes[k];
      }
      mn = *lo;
      mx = *hi;
      return true;
    }
  }
  return false;
}

// A chunk's levels (one per value slot: a value, a null or an empty list) and the values they
// place.
struct Levels {
  int max_def = 0, max_rep = 0;
  std::vector<uint32_t> reps, defs;
  std::vector<std::size_t> present;    // value indices, in level order
  std::vector<std::size_t> row_start;  // level index at which row r starts (rows + 1)
  std::size_t count = 0;
};

Levels make_levels(const ColumnSpec& spec, const Column& c, const std::string& at) {
  Levels l;
  l.max_def = spec.list ? (spec.optional ? 2 : 1) : (spec.optional ? 1 : 0);
  l.max_rep = spec.list ? 1 : 0;
  const int max_def = l.max_def;
  const std::size_t rows = c.rows();
  std::vector<uint32_t>& reps = l.reps;
  std::vector<uint32_t>& defs = l.defs;
  std::vector<std::size_t>& present = l.present;
  std::vector<std::size_t>& row_start = l.row_start;
  row_start.reserve(rows + 1);
  auto row_null = [&](std::size_t r) { return !c.row_valid.empty() && c.row_valid[r] == 0; };
  if (!c.element_valid.empty()) {
    throw Error(at + ": null list elements are not written (the schema's elements are required)");
  }
  for (std::size_t r = 0; r < rows; ++r) {
    row_start.push_back(max_def > 0 ? defs.size() : present.size());
    if (!spec.list) {
      if (max_def > 0) defs.push_back(row_null(r) ? 0 : 1);
      if (!row_null(r)) present.push_back(r);
      continue;
    }
    const auto b = static_cast<std::size_t>(c.offsets[r]);
    const auto e = static_cast<std::size_t>(c.offsets[r + 1]);
    if (row_null(r) || b == e) {
      reps.push_back(0);
      defs.push_back(row_null(r) ? 0 : static_cast<uint32_t>(max_def - 1));
      continue;
    }
    for (std::size_t k = b; k < e; ++k) {
      reps.push_back(k == b ? 0 : 1);
      defs.push_back(static_cast<uint32_t>(max_def));
      present.push_back(k);
    }
  }
  l.count = max_def > 0 ? defs.size() : present.size();
  row_start.push_back(l.count);
  return l;
}

// A chunk's dictionary: used when its page and the indices take fewer bytes than PLAIN would.
struct Dictionary {
  bool used = false;
  std::vector<std::size_t> values;  // the value index of each entry
  std::vector<uint32_t> index_of;   // per present value, its entry
};

Dictionary choose_dictionary(const Column& c, const std::vector<std::size_t>& present,
                             const WriterOptions& opt) {
  Dictionary d;
  std::vector<uint32_t>& index_of = d.index_of;
  std::vector<std::size_t>& dict_values = d.values;
  if (opt.dictionary && c.type != Type::kBoolean && !present.empty()) {
    std::unordered_map<std::string, uint32_t> seen;
    std::size_t dict_bytes = 0, plain_bytes = 0;
    index_of.reserve(present.size());
    bool over = false;
    for (std::size_t k : present) {
      std::string key = key_of(c, k);
      plain_bytes += key.size() + (c.type == Type::kByteArray ? 4 : 0);
      auto [it, fresh] = seen.try_emplace(std::move(key), static_cast<uint32_t>(seen.size()));
      if (fresh) {
        dict_values.push_back(k);
        dict_bytes += it->first.size() + (c.type == Type::kByteArray ? 4 : 0);
        if (dict_bytes > opt.dictionary_max_bytes) {
          over = true;
          break;
        }
      }
      index_of.push_back(it->second);
    }
    if (!over) {
      const int w = detail::bit_width(static_cast<uint32_t>(dict_values.size() - 1));
      const std::size_t index_bytes = (present.size() * static_cast<std::size_t>(w) + 7) / 8;
      d.used = dict_bytes + index_bytes < plain_bytes;
    }
  }
  return d;
}

// Levels, nulls and rows of one data page.
struct PageCounts {
  std::size_t levels = 0;
  std::size_t nulls = 0;
  std::size_t rows = 0;
};

// One data page's header and payload (v1: length-prefixed levels and the values, compressed
// together; v2: the levels as they are, then the compressed values), per opt.data_page_version.
// Returns the payload to write after the header (body or packed).
const std::string& frame_data_page(const WriterOptions& opt, const PageCounts& k,
                                   fmt::Encoding::type enc, const fmt::Statistics* stats,
                                   bool has_reps, bool has_defs, const std::string& rep_bytes,
                                   const std::string& def_bytes, const std::string& values,
                                   std::string& body, std::string& packed, fmt::PageHeader& h) {
  if (opt.data_page_version == 2) {
    detail::compress(opt.codec, values, packed, opt.zstd_level);
    body.clear();
    body.append(rep_bytes).append(def_bytes).append(packed);
    h.type = fmt::PageType::DATA_PAGE_V2;
    h.uncompressed_page_size =
        static_cast<int32_t>(rep_bytes.size() + def_bytes.size() + values.size());
    h.compressed_page_size = static_cast<int32_t>(body.size());
    fmt::DataPageHeaderV2 dh;
    dh.num_values = static_cast<int32_t>(k.levels);
    dh.num_nulls = static_cast<int32_t>(k.nulls);
    dh.num_rows = static_cast<int32_t>(k.rows);
    dh.encoding = enc;
    dh.definition_levels_byte_length = static_cast<int32_t>(def_bytes.size());
    dh.repetition_levels_byte_length = static_cast<int32_t>(rep_bytes.size());
    dh.__set_is_compressed(opt.codec != Codec::kUncompressed);
    if (stats != nullptr) dh.__set_statistics(*stats);
    h.__set_data_page_header_v2(dh);
    return body;
  }
  body.clear();
  if (has_reps) {
    detail::put_le(static_cast<uint32_t>(rep_bytes.size()), body);
    body.append(rep_bytes);
  }
  if (has_defs) {
    detail::put_le(static_cast<uint32_t>(def_bytes.size()), body);
    body.append(def_bytes);
  }
  body.append(values);
  detail::compress(opt.codec, body, packed, opt.zstd_level);
  h.type = fmt::PageType::DATA_PAGE;
  h.uncompressed_page_size = static_cast<int32_t>(body.size());
  h.compressed_page_size = static_cast<int32_t>(packed.size());
  fmt::DataPageHeader dh;
  dh.num_values = static_cast<int32_t>(k.levels);
  dh.encoding = enc;
  dh.definition_level_encoding = fmt::Encoding::RLE;
  dh.repetition_level_encoding = fmt::Encoding::RLE;
  if (stats != nullptr) dh.__set_statistics(*stats);
  h.__set_data_page_header(dh);
  return packed;
}

}  // namespace

struct Writer::Impl {
  std::string path, tmp;
  std::vector<ColumnSpec> schema;
  WriterOptions opt;
  std::FILE* f = nullptr;
  uint64_t offset = 0;
  fmt::FileMetaData meta;
  int64_t rows_total = 0;
  bool finished = false;

  [[nodiscard]] std::string where() const { return "parquet " + path; }

  void write(std::string_view b) {
    if (!b.empty() && std::fwrite(b.data(), 1, b.size(), f) != b.size()) {
      throw Error(where() + ": write failed: " + std::strerror(errno));
    }
    offset += b.size();
  }

  fmt::ColumnChunk write_chunk(const ColumnSpec& spec, const Column& c);
};

fmt::ColumnChunk Writer::Impl::write_chunk(const ColumnSpec& spec, const Column& c) {
  const std::string at = where() + ": row group " + std::to_string(meta.row_groups.size()) +
                         ", column '" + spec.name + "'";
  const Levels lv = make_levels(spec, c, at);
  const int max_def = lv.max_def, max_rep = lv.max_rep;
  const std::vector<uint32_t>&reps = lv.reps, &defs = lv.defs;
  const std::vector<std::size_t>&present = lv.present, &row_start = lv.row_start;
  const std::size_t rows = c.rows(), nlevels = lv.count;
  const std::size_t null_count = nlevels - present.size();
  const Dictionary dict = choose_dictionary(c, present, opt);
  const bool use_dict = dict.used;
  const std::vector<std::size_t>& dict_values = dict.values;
  const std::vector<uint32_t>& index_of = dict.index_of;

  fmt::ColumnMetaData m;
  m.type = format_type(spec.type);
  m.codec = format_codec(opt.codec);
  m.path_in_schema = spec.list ? std::vector<std::string>{spec.name, "list", "element"}
                               : std::vector<std::string>{spec.name};
  m.num_values = static_cast<int64_t>(nlevels);
  int64_t total_uncompressed = 0, total_compressed = 0;
  std::string header, body, packed;
  const uint64_t chunk_start = offset;

  auto emit = [&](fmt::PageHeader& h, std::string_view payload) {
    header.clear();
    detail::thrift_write(h, header);
    write(header);
    write(payload);
    total_uncompressed += static_cast<int64_t>(header.size()) + h.uncompressed_page_size;
    total_compressed += static_cast<int64_t>(header.size() + payload.size());
  };

  if (use_dict) {
    m.__set_dictionary_page_offset(static_cast<int64_t>(offset));
    body.clear();
    put_plain_run(c, dict_values, body);
    detail::compress(opt.codec, body, packed, opt.zstd_level);
    fmt::PageHeader h;
    h.type = fmt::PageType::DICTIONARY_PAGE;
    h.uncompressed_page_size = static_cast<int32_t>(body.size());
    h.compressed_page_size = static_cast<int32_t>(packed.size());
    fmt::DictionaryPageHeader dh;
    dh.num_values = static_cast<int32_t>(dict_values.size());
    dh.encoding = fmt::Encoding::PLAIN;
    h.__set_dictionary_page_header(dh);
    emit(h, packed);
  }
  m.data_page_offset = static_cast<int64_t>(offset);
  const int index_width =
      use_dict ? detail::bit_width(static_cast<uint32_t>(dict_values.size() - 1)) : 0;

  // Data pages of whole rows, about page_values levels each.
  std::size_t r0 = 0, v0 = 0;  // first row, first value (in present) of the page
  std::string rep_bytes, def_bytes, values;
  while (r0 < rows) {
    std::size_t r1 = r0 + 1;
    while (r1 < rows && row_start[r1 + 1] - row_start[r0] <= opt.page_values) ++r1;
    const std::size_t l0 = row_start[r0], l1 = row_start[r1];
    const std::size_t n = l1 - l0;
    std::size_t v1 = v0;
    if (max_def > 0) {
      for (std::size_t i = l0; i < l1; ++i) v1 += defs[i] == static_cast<uint32_t>(max_def);
    } else {
      v1 = v0 + n;
    }
    rep_bytes.clear();
    def_bytes.clear();
    if (max_rep > 0) {
      detail::rle_encode(std::span(reps).subspan(l0, n), detail::bit_width(max_rep), rep_bytes);
    }
    if (max_def > 0) {
      detail::rle_encode(std::span(defs).subspan(l0, n),
                         detail::bit_width(static_cast<uint32_t>(max_def)), def_bytes);
    }
    values.clear();
    const std::span<const std::size_t> ks(present.data() + v0, v1 - v0);
    if (use_dict) {
      values.push_back(static_cast<char>(index_width));
      detail::rle_encode(std::span<const uint32_t>(index_of.data() + v0, v1 - v0), index_width,
                         values);
    } else {
      put_plain_run(c, ks, values);
    }
    fmt::Statistics ps;
    std::string mn, mx;
    if (opt.statistics) {
      ps.__set_null_count(static_cast<int64_t>(n - (v1 - v0)));
      if (min_max(c, ks, mn, mx)) {
        ps.__set_min_value(mn);
        ps.__set_max_value(mx);
      }
    }
    const fmt::Encoding::type enc = use_dict ? fmt::Encoding::RLE_DICTIONARY : fmt::Encoding::PLAIN;
    const PageCounts counts{n, n - (v1 - v0), r1 - r0};
    fmt::PageHeader h;
    const std::string& payload =
        frame_data_page(opt, counts, enc, opt.statistics ? &ps : nullptr, max_rep > 0, max_def > 0,
                        rep_bytes, def_bytes, values, body, packed, h);
    emit(h, payload);
    r0 = r1;
    v0 = v1;
  }
  m.encodings = use_dict ? std::vector<int32_t>{fmt::Encoding::PLAIN, fmt::Encoding::RLE,
                                                fmt::Encoding::RLE_DICTIONARY}
                         : std::vector<int32_t>{fmt::Encoding::PLAIN, fmt::Encoding::RLE};
  m.total_uncompressed_size = total_uncompressed;
  m.total_compressed_size = total_compressed;
  if (opt.statistics) {
    fmt::Statistics s;
    s.__set_null_count(static_cast<int64_t>(null_count));
    std::string mn, mx;
    if (min_max(c, present, mn, mx)) {
      s.__set_min_value(mn);
      s.__set_max_value(mx);
      if (c.type != Type::kByteArray) {  // the legacy fields: signed order, as the new ones
        s.__set_min(mn);
        s.__set_max(mx);
      }
    }
    m.__set_statistics(s);
  }
  fmt::ColumnChunk ch;
  ch.file_offset = static_cast<int64_t>(chunk_start);
  ch.__set_meta_data(m);
  return ch;
}

Writer::Writer(std::string path, std::vector<ColumnSpec> schema, WriterOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& w = *impl_;
  w.path = std::move(path);
  w.schema = std::move(schema);
  w.opt = std::move(options);
  if (w.opt.data_page_version != 1 && w.opt.data_page_version != 2) {
    throw Error(w.where() + ": data page version " + std::to_string(w.opt.data_page_version) +
                " (1 or 2)");
  }
  if (w.opt.page_values == 0) throw Error(w.where() + ": page_values 0");
  if (w.schema.empty()) throw Error(w.where() + ": no columns");
  for (std::size_t i = 0; i < w.schema.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (w.schema[i].name == w.schema[j].name) {
        throw Error(w.where() + ": column '" + w.schema[i].name + "' twice");
      }
    }
    if (w.schema[i].name.empty()) throw Error(w.where() + ": a column without a name");
  }
  w.tmp = w.path + ".tmp." + std::to_string(::getpid());
  w.f = std::fopen(w.tmp.c_str(), "wb");
  if (w.f == nullptr) {
    throw Error(w.where() + ": cannot create " + w.tmp + ": " + std::strerror(errno));
  }
  w.write("PAR1");

  // Schema: the root, then per column its element (flat) or its three (list).
  fmt::SchemaElement root;
  root.name = "schema";
  root.__set_num_children(static_cast<int32_t>(w.schema.size()));
  w.meta.schema.push_back(root);
  for (const ColumnSpec& s : w.schema) {
    auto leaf = [&](const std::string& name, fmt::FieldRepetitionType::type rep) {
      fmt::SchemaElement e;
      e.name = name;
      e.__set_type(format_type(s.type));
      e.__set_repetition_type(rep);
      if (s.type == Type::kByteArray && s.string) {
        e.__set_converted_type(fmt::ConvertedType::UTF8);
        fmt::LogicalType lt;
        lt.__set_STRING(fmt::StringType());
        e.__set_logicalType(lt);
      }
      return e;
    };
    const auto outer =
        s.optional ? fmt::FieldRepetitionType::OPTIONAL : fmt::FieldRepetitionType::REQUIRED;
    if (!s.list) {
      w.meta.schema.push_back(leaf(s.name, outer));
      continue;
    }
    fmt::SchemaElement l;
    l.name = s.name;
    l.__set_repetition_type(outer);
    l.__set_num_children(1);
    l.__set_converted_type(fmt::ConvertedType::LIST);
    fmt::LogicalType lt;
    lt.__set_LIST(fmt::ListType());
    l.__set_logicalType(lt);
    w.meta.schema.push_back(l);
    fmt::SchemaElement g;
    g.name = "list";
    g.__set_repetition_type(fmt::FieldRepetitionType::REPEATED);
    g.__set_num_children(1);
    w.meta.schema.push_back(g);
    w.meta.schema.push_back(leaf("element", fmt::FieldRepetitionType::REQUIRED));
  }
}

Writer::~Writer() {
  if (impl_->f != nullptr) std::fclose(impl_->f);
  if (!impl_->finished) std::remove(impl_->tmp.c_str());
}

void Writer::write_row_group(std::span<const Column> columns) {
  Impl& w = *impl_;
  if (w.finished) throw Error(w.where() + ": write after finish");
  const std::string at = w.where() + ": row group " + std::to_string(w.meta.row_groups.size());
  if (columns.size() != w.schema.size()) {
    throw Error(at + ": " + std::to_string(columns.size()) + " columns given, the schema has " +
                std::to_string(w.schema.size()));
  }
  const std::size_t rows = columns[0].rows();
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const Column& c = columns[i];
    const ColumnSpec& s = w.schema[i];
    const std::string col = at + ", column '" + s.name + "'";
    if (c.type != s.type || c.list != s.list) {
      throw Error(col + ": values of " + type_name(c.type) + (c.list ? " lists" : "") +
                  ", the schema says " + type_name(s.type) + (s.list ? " lists" : ""));
    }
    if (c.list) {
      if (c.offsets.empty() || c.offsets.front() != 0 ||
          c.offsets.back() != static_cast<int64_t>(c.values()) ||
          !std::is_sorted(c.offsets.begin(), c.offsets.end())) {
        throw Error(col + ": list offsets do not cover the values in order");
      }
    }
    if (c.rows() != rows) {
      throw Error(col + ": " + std::to_string(c.rows()) + " rows, column '" + w.schema[0].name +
                  "' has " + std::to_string(rows));
    }
    if (!c.row_valid.empty() && (c.row_valid.size() != rows || !s.optional)) {
      throw Error(col + (s.optional ? ": row_valid does not have a flag per row"
                                    : ": nulls in a required column"));
    }
  }
  fmt::RowGroup rg;
  rg.num_rows = static_cast<int64_t>(rows);
  rg.__set_file_offset(static_cast<int64_t>(w.offset));
  int64_t total = 0, compressed = 0;
  for (std::size_t i = 0; i < columns.size(); ++i) {
    rg.columns.push_back(w.write_chunk(w.schema[i], columns[i]));
    total += rg.columns.back().meta_data.total_uncompressed_size;
    compressed += rg.columns.back().meta_data.total_compressed_size;
  }
  rg.total_byte_size = total;
  rg.__set_total_compressed_size(compressed);
  rg.__set_ordinal(static_cast<int16_t>(std::min<std::size_t>(w.meta.row_groups.size(), 32767)));
  w.meta.row_groups.push_back(std::move(rg));
  w.rows_total += static_cast<int64_t>(rows);
}

void Writer::set_metadata(std::string key, std::string value) {
  fmt::KeyValue kv;
  kv.key = std::move(key);
  kv.__set_value(std::move(value));
  impl_->meta.key_value_metadata.push_back(std::move(kv));
  impl_->meta.__isset.key_value_metadata = true;
}

void Writer::finish() {
  Impl& w = *impl_;
  if (w.finished) return;
  w.meta.version = w.opt.data_page_version == 2 ? 2 : 1;
  w.meta.num_rows = w.rows_total;
  w.meta.__set_created_by(w.opt.created_by);
  std::vector<fmt::ColumnOrder> orders(w.schema.size());
  for (auto& o : orders) o.__set_TYPE_ORDER(fmt::TypeDefinedOrder());
  w.meta.__set_column_orders(orders);
  std::string footer;
  detail::thrift_write(w.meta, footer);
  w.write(footer);
  std::string tail;
  detail::put_le(static_cast<uint32_t>(footer.size()), tail);
  tail.append("PAR1");
  w.write(tail);
  const bool ok = std::fflush(w.f) == 0;
  const int closed = std::fclose(w.f);
  w.f = nullptr;
  if (!ok || closed != 0) throw Error(w.where() + ": write failed: " + std::strerror(errno));
  std::error_code ec;
  std::filesystem::rename(w.tmp, w.path, ec);
  if (ec) throw Error(w.where() + ": cannot rename " + w.tmp + ": " + ec.message());
  w.finished = true;
}

int64_t Writer::rows_written() const noexcept { return impl_->rows_total; }

}  // namespace openmaster::dataset::parquet
