// Apache Parquet files, read and written: what LeRobot datasets hold (as pyarrow and other writers
// produce them) and what `openmaster export --lerobot` writes.
//
// Columns are flat (a required or optional value per row) or single-level lists (the 3-level
// LIST form: `name (LIST)` → repeated `list` → `element`; also the legacy 2-level repeated
// form when read). Physical types BOOLEAN, INT32, INT64, FLOAT, DOUBLE, BYTE_ARRAY (strings).
// Pages: data page v1 and v2, dictionary pages; encodings PLAIN, PLAIN_DICTIONARY /
// RLE_DICTIONARY, RLE (levels, booleans); codecs UNCOMPRESSED, SNAPPY, GZIP, ZSTD. Statistics (min,
// max, null count) are written per column chunk and read back. The file metadata is Thrift
// (compact protocol) generated from parquet.thrift.
//
// Reading streams by row group: open() reads only the footer; read_column(rg, c) reads and
// decodes one column chunk. Writing streams the same way: write_row_group() encodes and writes
// one row group; finish() writes the footer and renames the file into place (a file that was
// not finished is removed: no half-written dataset is left behind).
//
//   parquet::Writer w("ep.parquet", {{"timestamp", Type::kFloat}, {"action", Type::kFloat, true}});
//   w.write_row_group({timestamps, actions});
//   w.finish();
//   parquet::Reader r = parquet::Reader::open("ep.parquet");
//   parquet::Column a = r.read_column(0, *r.find("action"));
//
// Every error is a parquet::Error naming the file and, where it applies, the row group, column
// and page (with its byte offset).
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace openmaster::dataset::parquet {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Type { kBoolean, kInt32, kInt64, kFloat, kDouble, kByteArray };
enum class Codec { kUncompressed, kSnappy, kGzip, kZstd };

const char* type_name(Type t) noexcept;
const char* codec_name(Codec c) noexcept;

// A top-level column of the schema.
struct ColumnSpec {
  std::string name;
  Type type = Type::kDouble;
  bool list = false;      // a list of `type` per row (3-level LIST)
  bool optional = false;  // the row's value (or list) may be null
  bool string = false;    // kByteArray holding UTF-8 (STRING logical type)
};

// The values of one column over a row range. Only the vector of the column's type is used.
// Flat column: one value per row. List column: row r holds values [offsets[r], offsets[r+1]).
// Nulls: row_valid (per row; empty = none null) — a null row has no value (flat: its slot holds
// 0) or no list; element_valid (list elements; empty = none null) — a null element's slot holds 0.
struct Column {
  Type type = Type::kDouble;
  bool list = false;
  std::vector<uint8_t> b;  // kBoolean (0/1)
  std::vector<int32_t> i32;
  std::vector<int64_t> i64;
  std::vector<float> f32;
  std::vector<double> f64;
  std::vector<std::string> bytes;
  std::vector<int64_t> offsets;  // list columns: rows + 1 entries, offsets[0] = 0
  std::vector<uint8_t> row_valid;
  std::vector<uint8_t> element_valid;

  [[nodiscard]] std::size_t rows() const noexcept;
  [[nodiscard]] std::size_t values() const noexcept;  // values of the type's vector
};

// Statistics of a column chunk (over list elements for list columns): min/max as doubles for the
// numeric types (int64 beyond 2^53 rounds), as bytes for kByteArray.
struct Stats {
  bool has_min_max = false;
  double min = 0.0, max = 0.0;
  std::string min_bytes, max_bytes;
  std::optional<int64_t> null_count;
};

struct ColumnChunkInfo {
  Codec codec = Codec::kUncompressed;
  std::vector<std::string> encodings;  // names, as in the footer ("PLAIN", "RLE_DICTIONARY", …)
  int64_t num_values = 0;              // levels (values plus nulls and empty lists)
  int64_t compressed_bytes = 0, uncompressed_bytes = 0;
  bool dictionary = false;  // the chunk starts with a dictionary page
  Stats stats;
};

struct RowGroupInfo {
  int64_t num_rows = 0;
  std::vector<ColumnChunkInfo> columns;
};

// A leaf column as the reader resolved it from the schema.
struct ColumnInfo {
  ColumnSpec spec;                // top-level name, physical type, list / optional / string
  std::vector<std::string> path;  // path in the schema ("action", "list", "element")
  int max_definition = 0, max_repetition = 0;
  int list_definition = 0;        // list columns: the level at which the list has an element slot
  bool element_optional = false;  // list columns: elements may be null
};

class Reader {
 public:
  // The file's footer: schema, row groups. Throws Error (not Parquet, truncated, bad metadata,
  // a schema it cannot represent — naming the column).
  static Reader open(const std::string& path);
  // The same from bytes in memory (fuzzing; the name is used in messages).
  static Reader from_bytes(std::vector<uint8_t> bytes, std::string name = "<memory>");
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;
  ~Reader();

  [[nodiscard]] const std::string& name() const noexcept;
  [[nodiscard]] int64_t num_rows() const noexcept;
  [[nodiscard]] int num_row_groups() const noexcept;
  [[nodiscard]] const RowGroupInfo& row_group(int rg) const;
  [[nodiscard]] const std::vector<ColumnInfo>& columns() const noexcept;
  [[nodiscard]] std::optional<int> find(std::string_view name) const noexcept;
  [[nodiscard]] const std::map<std::string, std::string>& key_value_metadata() const noexcept;
  [[nodiscard]] const std::string& created_by() const noexcept;

  // Decodes column `column` of row group `rg` (reads only that chunk's bytes).
  [[nodiscard]] Column read_column(int rg, int column) const;
  // Every row group of a column, appended (a whole column of a file).
  [[nodiscard]] Column read_column(int column) const;

 private:
  struct Impl;
  explicit Reader(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct WriterOptions {
  Codec codec = Codec::kZstd;
  int zstd_level = 3;
  int data_page_version = 1;                   // 1 or 2
  bool dictionary = true;                      // dictionary-encode a chunk while it pays
  std::size_t dictionary_max_bytes = 1 << 20;  // PLAIN when the dictionary would grow past this
  std::size_t page_values = 1 << 16;           // values (levels) per data page
  bool statistics = true;
  std::string created_by = "OpenMaster";
};

class Writer {
 public:
  // Writes to `path` + ".tmp.<pid>" until finish() renames it to `path`.
  Writer(std::string path, std::vector<ColumnSpec> schema, WriterOptions options = {});
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  ~Writer();  // unfinished: the partial file is removed

  // One row group: a Column per schema column, in order, all with the same rows (checked).
  void write_row_group(std::span<const Column> columns);
  void set_metadata(std::string key, std::string value);
  void finish();  // footer, fsync-free close and rename; throws Error on I/O failure

  [[nodiscard]] int64_t rows_written() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Builders for Column (the values a Writer takes).
Column make_column(Type type, bool list = false);
void append_row(Column& c, std::span<const float> list_values);
void append_row(Column& c, std::span<const double> list_values);

}  // namespace openmaster::dataset::parquet
