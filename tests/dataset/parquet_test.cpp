// Parquet in C++: the RLE / bit-packed hybrid against bytes written out by hand from the format's
// description; files written and read back over every codec, page version and dictionary
// setting, flat and list columns with nulls and empty lists, several row groups; footer facts
// (statistics, encodings, key-value metadata); and malformed files, each refused naming where.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "dataset/parquet.hpp"
#include "dataset/parquet_encoding.hpp"
#include "dataset/parquet_thrift.hpp"

namespace openmaster::dataset::parquet {
namespace {

namespace fs = std::filesystem;

std::string hex(const std::string& s) {
  static const char* d = "0123456789abcdef";
  std::string o;
  for (unsigned char c : s) {
    o.push_back(d[c >> 4]);
    o.push_back(d[c & 15]);
  }
  return o;
}

TEST(ParquetRle, RunsAndBitPackedGroupsAreTheFormatsBytes) {
  // Ten 1s at width 1: one RLE run, header 10<<1 = 0x14, value in one byte.
  std::string out;
  std::vector<uint32_t> ten(10, 1);
  detail::rle_encode(ten, 1, out);
  EXPECT_EQ(hex(out), "1401");
  // 0..7 at width 3: one bit-packed group, header (1<<1)|1 = 0x03, then the format's example
  // bytes 10001000 11000110 11111010 (LSB first).
  out.clear();
  std::vector<uint32_t> seq = {0, 1, 2, 3, 4, 5, 6, 7};
  detail::rle_encode(seq, 3, out);
  EXPECT_EQ(hex(out), "0388c6fa");
  // Three literals then a run of nine 2s: the literals are topped up to a group of 8 from the run
  // (8 values bit-packed: 0 1 0 2 2 2 2 2), the remaining 4 2s are too short for a run and go
  // into a second group padded with zeros.
  out.clear();
  std::vector<uint32_t> mix = {0, 1, 0, 2, 2, 2, 2, 2, 2, 2, 2, 2};
  detail::rle_encode(mix, 2, out);
  std::vector<uint32_t> back;
  detail::rle_decode(reinterpret_cast<const uint8_t*>(out.data()), out.size(), 2, mix.size(), 3,
                     back);
  EXPECT_EQ(back, mix);
  // Width 0: every value 0, runs without value bytes.
  out.clear();
  std::vector<uint32_t> zeros(5, 0);
  detail::rle_encode(zeros, 0, out);
  detail::rle_decode(reinterpret_cast<const uint8_t*>(out.data()), out.size(), 0, 5, 0, back);
  EXPECT_EQ(back, zeros);
}

TEST(ParquetRle, RandomLevelsRoundTripAndBadDataIsNamed) {
  std::mt19937 rng(3);
  for (int width : {1, 2, 3, 7, 8, 13, 20}) {
    std::vector<uint32_t> v;
    const uint32_t max = width == 32 ? 0xFFFFFFFFu : (1u << width) - 1;
    for (int i = 0; i < 5000; ++i) {
      // Runs and noise mixed.
      const uint32_t x = rng() & max;
      const int run = (rng() % 4 == 0) ? static_cast<int>(rng() % 40) : 1;
      for (int k = 0; k < run; ++k) v.push_back(x);
    }
    std::string out;
    detail::rle_encode(v, width, out);
    std::vector<uint32_t> back;
    detail::rle_decode(reinterpret_cast<const uint8_t*>(out.data()), out.size(), width, v.size(),
                       max, back);
    EXPECT_EQ(back, v) << "width " << width;
  }
  std::vector<uint32_t> back;
  const uint8_t cut[] = {0x14};  // a run header without its value
  EXPECT_THROW(detail::rle_decode(cut, 1, 1, 10, 1, back), detail::DecodeError);
  const uint8_t over[] = {0x14, 0x05};  // value 5 where levels go to 1
  try {
    detail::rle_decode(over, 2, 3, 10, 1, back);
    FAIL();
  } catch (const detail::DecodeError& e) {
    EXPECT_NE(std::string(e.what()).find("above its maximum 1"), std::string::npos) << e.what();
  }
  const uint8_t short_data[] = {0x06, 0x01};  // 3 values where 10 are asked for
  EXPECT_THROW(detail::rle_decode(short_data, 2, 1, 10, 1, back), detail::DecodeError);
}

struct Table {
  std::vector<ColumnSpec> schema;
  std::vector<Column> columns;  // one row group
};

// A table of every supported kind: required and optional scalars of each type, a string column,
// float and double lists (some empty, some null), with repeats for the dictionary.
Table sample_table(std::size_t rows, uint32_t seed) {
  std::mt19937 rng(seed);
  Table t;
  t.schema = {{"timestamp", Type::kFloat},
              {"frame_index", Type::kInt64},
              {"episode_index", Type::kInt64},
              {"flag", Type::kBoolean},
              {"count", Type::kInt32, false, true},
              {"value", Type::kDouble, false, true},
              {"task", Type::kByteArray, false, false, true},
              {"action", Type::kFloat, true},
              {"state", Type::kDouble, true, true}};
  Column ts = make_column(Type::kFloat), fi = make_column(Type::kInt64),
         ei = make_column(Type::kInt64), fl = make_column(Type::kBoolean),
         ct = make_column(Type::kInt32), va = make_column(Type::kDouble),
         tk = make_column(Type::kByteArray), ac = make_column(Type::kFloat, true),
         st = make_column(Type::kDouble, true);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t r = 0; r < rows; ++r) {
    ts.f32.push_back(static_cast<float>(r) / 30.0F);
    fi.i64.push_back(static_cast<int64_t>(r));
    ei.i64.push_back(static_cast<int64_t>(r / 100));
    fl.b.push_back(rng() % 3 == 0 ? 1 : 0);
    const bool null_count = rng() % 7 == 0;
    ct.i32.push_back(null_count ? 0 : static_cast<int32_t>(rng() % 5) - 2);
    ct.row_valid.push_back(null_count ? 0 : 1);
    const bool null_value = rng() % 11 == 0;
    va.f64.push_back(null_value ? 0.0 : u(rng) * 1e3);
    va.row_valid.push_back(null_value ? 0 : 1);
    tk.bytes.push_back(r % 3 == 0 ? "suturing" : (r % 3 == 1 ? "knot tying" : "needle \xc3\xa9"));
    std::vector<float> a(r % 13 == 5 ? 0 : 6);
    for (float& x : a) x = static_cast<float>(u(rng));
    append_row(ac, a);
    const bool null_state = r % 17 == 3;
    std::vector<double> s(null_state ? 0 : 1 + r % 4);
    for (double& x : s) x = u(rng);
    append_row(st, s);
    st.row_valid.push_back(null_state ? 0 : 1);
  }
  t.columns = {ts, fi, ei, fl, ct, va, tk, ac, st};
  return t;
}

// The rows [r0, r1) of a column (the Writer takes row groups; the test slices one table).
Column slice(const Column& c, std::size_t r0, std::size_t r1) {
  Column o = make_column(c.type, c.list);
  auto cut = [](const auto& v, std::size_t a, std::size_t b) {
    return std::decay_t<decltype(v)>(v.begin() + static_cast<std::ptrdiff_t>(a),
                                     v.begin() + static_cast<std::ptrdiff_t>(b));
  };
  std::size_t v0 = r0, v1 = r1;
  if (c.list) {
    v0 = static_cast<std::size_t>(c.offsets[r0]);
    v1 = static_cast<std::size_t>(c.offsets[r1]);
    o.offsets.clear();
    for (std::size_t r = r0; r <= r1; ++r) {
      o.offsets.push_back(c.offsets[r] - static_cast<int64_t>(v0));
    }
  }
  switch (c.type) {
    case Type::kBoolean:
      o.b = cut(c.b, v0, v1);
      break;
    case Type::kInt32:
      o.i32 = cut(c.i32, v0, v1);
      break;
    case Type::kInt64:
      o.i64 = cut(c.i64, v0, v1);
      break;
    case Type::kFloat:
      o.f32 = cut(c.f32, v0, v1);
      break;
    case Type::kDouble:
      o.f64 = cut(c.f64, v0, v1);
      break;
    case Type::kByteArray:
      o.bytes = cut(c.bytes, v0, v1);
      break;
  }
  if (!c.row_valid.empty()) o.row_valid = cut(c.row_valid, r0, r1);
  return o;
}

void expect_same(const Column& got, const Column& want, const std::string& what) {
  EXPECT_EQ(got.rows(), want.rows()) << what;
  EXPECT_EQ(got.offsets, want.offsets) << what;
  EXPECT_EQ(got.b, want.b) << what;
  EXPECT_EQ(got.i32, want.i32) << what;
  EXPECT_EQ(got.i64, want.i64) << what;
  EXPECT_EQ(got.bytes, want.bytes) << what;
  ASSERT_EQ(got.f32.size(), want.f32.size()) << what;
  for (std::size_t i = 0; i < got.f32.size(); ++i) {
    ASSERT_EQ(std::memcmp(&got.f32[i], &want.f32[i], 4), 0) << what << " value " << i;
  }
  ASSERT_EQ(got.f64.size(), want.f64.size()) << what;
  for (std::size_t i = 0; i < got.f64.size(); ++i) {
    ASSERT_EQ(std::memcmp(&got.f64[i], &want.f64[i], 8), 0) << what << " value " << i;
  }
  // A column without nulls may come back without the mask, or with one of all 1s.
  auto norm = [](std::vector<uint8_t> v, std::size_t n) {
    if (v.empty()) v.assign(n, 1);
    return v;
  };
  EXPECT_EQ(norm(got.row_valid, got.rows()), norm(want.row_valid, want.rows())) << what;
  EXPECT_EQ(norm(got.element_valid, got.values()), norm(want.element_valid, want.values())) << what;
}

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() /
         ("openmaster_parquet_" + name + "_" + std::to_string(::getpid()) + ".parquet");
}

struct Variant {
  Codec codec;
  int page_version;
  bool dictionary;
};

class ParquetRoundTrip : public ::testing::TestWithParam<Variant> {};

TEST_P(ParquetRoundTrip, EveryColumnComesBackBitForBitOverSeveralRowGroupsAndPages) {
  const Variant v = GetParam();
  const Table t = sample_table(2500, 11);
  const fs::path path = temp_file(std::string(codec_name(v.codec)) + "_v" +
                                  std::to_string(v.page_version) + (v.dictionary ? "_d" : ""));
  WriterOptions opt;
  opt.codec = v.codec;
  opt.data_page_version = v.page_version;
  opt.dictionary = v.dictionary;
  opt.page_values = 700;  // several pages per chunk; pages hold whole rows
  const std::vector<std::size_t> cuts = {0, 1000, 1999, 2500};
  {
    Writer w(path.string(), t.schema, opt);
    for (std::size_t g = 0; g + 1 < cuts.size(); ++g) {
      std::vector<Column> rg;
      for (const Column& c : t.columns) rg.push_back(slice(c, cuts[g], cuts[g + 1]));
      w.write_row_group(rg);
    }
    w.set_metadata("info", "{\"fps\": 30}");
    w.finish();
  }
  const Reader r = Reader::open(path.string());
  EXPECT_EQ(r.num_rows(), 2500);
  ASSERT_EQ(r.num_row_groups(), 3);
  EXPECT_EQ(r.row_group(1).num_rows, 999);
  EXPECT_EQ(r.key_value_metadata().at("info"), "{\"fps\": 30}");
  EXPECT_EQ(r.created_by(), "OpenMaster");
  ASSERT_EQ(r.columns().size(), t.schema.size());
  for (std::size_t c = 0; c < t.schema.size(); ++c) {
    const ColumnInfo& info = r.columns()[c];
    EXPECT_EQ(info.spec.name, t.schema[c].name);
    EXPECT_EQ(info.spec.type, t.schema[c].type);
    EXPECT_EQ(info.spec.list, t.schema[c].list);
    EXPECT_EQ(info.spec.optional, t.schema[c].optional);
    expect_same(r.read_column(static_cast<int>(c)), t.columns[c], t.schema[c].name);
    // Row group by row group too.
    for (int g = 0; g < 3; ++g) {
      expect_same(r.read_column(g, static_cast<int>(c)),
                  slice(t.columns[c], cuts[static_cast<std::size_t>(g)],
                        cuts[static_cast<std::size_t>(g) + 1]),
                  t.schema[c].name + " row group " + std::to_string(g));
    }
  }
  // The footer: codec, the dictionary where it pays (the repeating episode index, the three task
  // strings), statistics.
  const ColumnChunkInfo& ep = r.row_group(0).columns[2];
  EXPECT_EQ(ep.codec, v.codec);
  EXPECT_EQ(ep.dictionary, v.dictionary);
  EXPECT_EQ(r.row_group(0).columns[6].dictionary, v.dictionary);
  EXPECT_FALSE(r.row_group(0).columns[0].dictionary);  // distinct timestamps: PLAIN
  ASSERT_TRUE(ep.stats.has_min_max);
  EXPECT_EQ(ep.stats.min, 0.0);
  EXPECT_EQ(ep.stats.max, 9.0);
  EXPECT_EQ(ep.stats.null_count, 0);
  const ColumnChunkInfo& ct = r.row_group(2).columns[4];
  int64_t nulls = 0;
  for (std::size_t i = 1999; i < 2500; ++i) nulls += t.columns[4].row_valid[i] == 0;
  EXPECT_EQ(ct.stats.null_count, nulls);
  EXPECT_EQ(ct.stats.min, -2.0);
  EXPECT_EQ(ct.stats.max, 2.0);
  const ColumnChunkInfo& task = r.row_group(0).columns[6];
  EXPECT_EQ(task.stats.min_bytes, "knot tying");  // bytes in unsigned order
  EXPECT_EQ(task.stats.max_bytes, "suturing");
  fs::remove(path);
}

INSTANTIATE_TEST_SUITE_P(
    Variants, ParquetRoundTrip,
    ::testing::Values(Variant{Codec::kUncompressed, 1, false}, Variant{Codec::kSnappy, 1, true},
                      Variant{Codec::kZstd, 1, true}, Variant{Codec::kZstd, 2, true},
                      Variant{Codec::kSnappy, 2, false}, Variant{Codec::kUncompressed, 2, true},
                      Variant{Codec::kGzip, 1, true}),
    [](const ::testing::TestParamInfo<Variant>& i) {
      return std::string(codec_name(i.param.codec)) + "_v" + std::to_string(i.param.page_version) +
             (i.param.dictionary ? "_dict" : "_plain");
    });

TEST(ParquetWriter, RefusesWhatTheSchemaDoesNotSayAndLeavesNoFileUnfinished) {
  const fs::path path = temp_file("refuse");
  {
    Writer w(path.string(), {{"a", Type::kInt64}, {"b", Type::kFloat, true}});
    Column a = make_column(Type::kInt64);
    a.i64 = {1, 2, 3};
    Column b = make_column(Type::kFloat, true);
    append_row(b, std::vector<float>{1.0F});
    append_row(b, std::vector<float>{});
    try {
      w.write_row_group(std::vector<Column>{a, b});
      FAIL();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("column 'b': 2 rows, column 'a' has 3"),
                std::string::npos)
          << e.what();
    }
    Column wrong = make_column(Type::kDouble);
    wrong.f64 = {1, 2, 3};
    try {
      w.write_row_group(std::vector<Column>{wrong, b});
      FAIL();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("column 'a': values of DOUBLE, the schema says INT64"),
                std::string::npos)
          << e.what();
    }
    Column nulls = a;
    nulls.row_valid = {1, 0, 1};
    EXPECT_THROW(w.write_row_group(std::vector<Column>{nulls, b}), Error);  // 'a' is required
  }                                                                         // not finished
  EXPECT_FALSE(fs::exists(path));
  for (const auto& e : fs::directory_iterator(path.parent_path())) {
    EXPECT_EQ(e.path().string().find(path.filename().string() + ".tmp."), std::string::npos);
  }
  EXPECT_THROW(Writer(path.string(), {{"a", Type::kInt64}, {"a", Type::kFloat}}), Error);
}

// A small valid file's bytes.
std::vector<uint8_t> small_file(const fs::path& path, WriterOptions opt = {}) {
  Table t = sample_table(300, 5);
  {
    Writer w(path.string(), t.schema, opt);
    w.write_row_group(t.columns);
    w.finish();
  }
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string open_error(const std::vector<uint8_t>& bytes) {
  try {
    const Reader r = Reader::from_bytes(bytes, "bad.parquet");
    for (int g = 0; g < r.num_row_groups(); ++g) {
      for (std::size_t c = 0; c < r.columns().size(); ++c) {
        (void)r.read_column(g, static_cast<int>(c));
      }
    }
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ParquetReader, MalformedFilesAreRefusedNamingTheFileRowGroupColumnAndPage) {
  const fs::path path = temp_file("malformed");
  WriterOptions opt;
  opt.codec = Codec::kUncompressed;
  opt.dictionary = false;
  const std::vector<uint8_t> good = small_file(path, opt);
  ASSERT_EQ(open_error(good), "");
  auto has = [](const std::string& error, const std::string& part) {
    return error.find(part) != std::string::npos;
  };

  // Truncated: the end magic gone; then the footer length beyond the file.
  std::vector<uint8_t> cut(good.begin(), good.end() - 5);
  EXPECT_TRUE(has(open_error(cut), "parquet bad.parquet: no PAR1 at the end: truncated"))
      << open_error(cut);
  std::vector<uint8_t> long_footer = good;
  long_footer[good.size() - 6] = 0x7F;
  EXPECT_TRUE(has(open_error(long_footer), "does not fit in the file")) << open_error(long_footer);
  std::vector<uint8_t> half(good.begin(),
                            good.begin() + static_cast<std::ptrdiff_t>(good.size() / 2));
  half.insert(half.end(), good.end() - 8, good.end());
  EXPECT_TRUE(has(open_error(half), "footer")) << open_error(half);

  // A bad page header: the first page of the first column (it starts after the magic).
  std::vector<uint8_t> page = good;
  for (std::size_t i = 4; i < 12; ++i) page[i] = 0xFF;
  EXPECT_TRUE(has(open_error(page), "row group 0, column 'timestamp', page 0 (offset 4): "))
      << open_error(page);

  // Footer surgery through the format's own structures.
  const uint32_t flen = static_cast<uint32_t>(good[good.size() - 8]) |
                        (static_cast<uint32_t>(good[good.size() - 7]) << 8) |
                        (static_cast<uint32_t>(good[good.size() - 6]) << 16) |
                        (static_cast<uint32_t>(good[good.size() - 5]) << 24);
  auto with_footer = [&](const std::function<void(detail::fmt::FileMetaData&)>& change) {
    detail::fmt::FileMetaData meta;
    (void)detail::thrift_read(good.data() + good.size() - 8 - flen, flen, meta);
    change(meta);
    std::string footer;
    detail::thrift_write(meta, footer);
    std::vector<uint8_t> out(good.begin(), good.end() - 8 - flen);
    out.insert(out.end(), footer.begin(), footer.end());
    const auto n = static_cast<uint32_t>(footer.size());
    for (int k = 0; k < 4; ++k) out.push_back(static_cast<uint8_t>(n >> (8 * k)));
    for (char c : std::string("PAR1")) out.push_back(static_cast<uint8_t>(c));
    return out;
  };
  // The wrong column type: the chunk says INT64 where the schema says FLOAT.
  const std::string type_error = open_error(with_footer([](detail::fmt::FileMetaData& m) {
    m.row_groups[0].columns[0].meta_data.type = detail::fmt::Type::INT64;
  }));
  EXPECT_TRUE(has(type_error,
                  "row group 0, column 'timestamp': the chunk's type is INT64, the "
                  "schema's FLOAT"))
      << type_error;
  // A schema element's type changed instead: the leaf is INT32, the chunk FLOAT.
  const std::string schema_error = open_error(with_footer(
      [](detail::fmt::FileMetaData& m) { m.schema[1].type = detail::fmt::Type::INT32; }));
  EXPECT_TRUE(has(schema_error, "the chunk's type is FLOAT, the schema's INT32")) << schema_error;
  // An unsupported codec, and a codec that is not what the pages hold.
  const std::string gzip = open_error(with_footer([](detail::fmt::FileMetaData& m) {
    m.row_groups[0].columns[3].meta_data.codec = detail::fmt::CompressionCodec::LZO;
  }));
  EXPECT_TRUE(has(gzip, "column 'flag': codec LZO not supported")) << gzip;
  const std::string snappy = open_error(with_footer([](detail::fmt::FileMetaData& m) {
    m.row_groups[0].columns[1].meta_data.codec = detail::fmt::CompressionCodec::SNAPPY;
  }));
  EXPECT_TRUE(has(snappy, "column 'frame_index', page 0")) << snappy;
  EXPECT_TRUE(has(snappy, "snappy data does not decompress")) << snappy;
  // Row counts that disagree; a nested group; a chunk that points past the end.
  EXPECT_TRUE(has(open_error(with_footer([](detail::fmt::FileMetaData& m) { m.num_rows = 7; })),
                  "the row groups hold 300 rows, the footer says 7"));
  EXPECT_TRUE(has(open_error(with_footer([](detail::fmt::FileMetaData& m) {
                    m.row_groups[0].num_rows = 299;
                    m.num_rows = 299;
                  })),
                  "300 rows decoded, the row group has 299"));
  EXPECT_TRUE(has(open_error(with_footer([](detail::fmt::FileMetaData& m) {
                    m.row_groups[0].columns[8].meta_data.data_page_offset = 1 << 30;
                  })),
                  "column 'state': "));
  EXPECT_TRUE(has(open_error(with_footer([](detail::fmt::FileMetaData& m) {
                    m.schema[8].converted_type = detail::fmt::ConvertedType::MAP;
                    m.schema[8].__isset.logicalType = false;
                  })),
                  "column 'action': a group that is not a single-level list"));
  EXPECT_TRUE(has(open_error({'P', 'A', 'R', '1'}), "too short for a Parquet file"));
  try {
    (void)Reader::open("/nonexistent/x.parquet");
    FAIL();
  } catch (const Error& e) {
    EXPECT_TRUE(has(e.what(), "parquet /nonexistent/x.parquet: cannot open")) << e.what();
  }
  fs::remove(path);
}

// Dictionary pages: an index past the dictionary's end is refused, not read out of bounds.
TEST(ParquetReader, ADictionaryIndexPastTheDictionaryIsNamed) {
  const fs::path path = temp_file("dict");
  WriterOptions opt;
  opt.codec = Codec::kUncompressed;
  opt.dictionary = true;
  Column e = make_column(Type::kInt64);
  for (int i = 0; i < 64; ++i) e.i64.push_back(i % 3);
  {
    Writer w(path.string(), {{"episode_index", Type::kInt64}}, opt);
    w.write_row_group(std::vector<Column>{e});
    w.finish();
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<uint8_t> b{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  {
    const Reader r = Reader::from_bytes(b);
    ASSERT_TRUE(r.row_group(0).columns[0].dictionary);
    EXPECT_EQ(r.read_column(0).i64, e.i64);
  }
  // The data page's indices: bit width 2, one bit-packed run of 8 groups (header 0x11), 0 1 2 0
  // 1 2 … Its first byte set to 0xFF reads as index 3 of a dictionary of 3.
  std::size_t at = 0;
  for (std::size_t i = 0; i + 2 < b.size(); ++i) {
    if (b[i] == 0x02 && b[i + 1] == 0x11) {
      at = i + 2;
      break;
    }
  }
  ASSERT_GT(at, 0u) << "bit width byte + bit-packed header not found";
  b[at] = 0xFF;
  const std::string err = open_error(b);
  EXPECT_NE(err.find("column 'episode_index', page 1"), std::string::npos) << err;
  EXPECT_NE(err.find("above its maximum 2"), std::string::npos) << err;
  fs::remove(path);
}

}  // namespace
}  // namespace openmaster::dataset::parquet
