// Parquet against independent implementations (tests/dataset/js, npm packages pinned there):
//  - Open-H-shaped CMR Versius LeRobot datasets (v2.1 per-episode files, v3.0 multi-episode
//    files and their meta tables) written by arrow-rs (parquet-wasm) and hyparquet-writer —
//    SNAPPY, ZSTD, GZIP and uncompressed; data pages v1 and v2; dictionary pages (RLE_DICTIONARY
//    and the legacy PLAIN_DICTIONARY, a chunk that falls back to PLAIN mid-way); list columns
//    with optional and required elements; several row groups — read with every value equal to
//    what the writer wrote (write_dataset.mjs's expected.json);
//  - files of our writer read by hyparquet (read_parquet.mjs, with its footer cross-checks), every
//    value, row group, codec, encoding and statistic as written;
//  - broken copies of an independent writer's file (write_malformed.mjs) each refused with an
//    error that names the file and what is wrong.

#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "dataset/parquet.hpp"
#include "support/test_tools.hpp"

namespace openmaster::dataset::parquet {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kJsDir = test_tools::js_dir("tests/dataset/js");

std::string prepare_node() {
  if (std::string why = test_tools::need_node(); !why.empty()) return why;
  return test_tools::need_npm_packages(kJsDir, {"parquet-wasm", "apache-arrow", "hyparquet",
                                                "hyparquet-compressors", "hyparquet-writer"});
}

fs::path scratch(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("openmaster_pqjs_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

json load_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

// Value k of a column against a JSON value (null, number, bool or string; floats bit for bit
// after rounding the JSON double to float, as the writer's Math.fround).
::testing::AssertionResult value_is(const Column& c, std::size_t k, bool valid, const json& want) {
  if (want.is_null()) {
    if (valid) return ::testing::AssertionFailure() << "a value where null was written";
    return ::testing::AssertionSuccess();
  }
  if (!valid)
    return ::testing::AssertionFailure() << "null where " << want.dump() << " was written";
  switch (c.type) {
    case Type::kBoolean:
      if (c.b[k] != (want.get<bool>() ? 1 : 0)) return ::testing::AssertionFailure() << "bool";
      break;
    case Type::kInt32:
      if (c.i32[k] != want.get<int64_t>()) {
        return ::testing::AssertionFailure() << c.i32[k] << " vs " << want.dump();
      }
      break;
    case Type::kInt64:
      if (c.i64[k] != want.get<int64_t>()) {
        return ::testing::AssertionFailure() << c.i64[k] << " vs " << want.dump();
      }
      break;
    case Type::kFloat: {
      const float w = static_cast<float>(want.get<double>());
      if (std::memcmp(&w, &c.f32[k], 4) != 0) {
        return ::testing::AssertionFailure() << c.f32[k] << " vs " << want.dump();
      }
      break;
    }
    case Type::kDouble: {
      const double w = want.get<double>();
      if (std::memcmp(&w, &c.f64[k], 8) != 0) {
        return ::testing::AssertionFailure() << c.f64[k] << " vs " << want.dump();
      }
      break;
    }
    case Type::kByteArray:
      if (c.bytes[k] != want.get<std::string>()) {
        return ::testing::AssertionFailure() << c.bytes[k] << " vs " << want.dump();
      }
      break;
  }
  return ::testing::AssertionSuccess();
}

// Every column of a file against the values its writer listed.
void expect_file(const fs::path& file, const json& want, const std::string& what) {
  SCOPED_TRACE(what);
  const Reader r = Reader::open(file.string());
  EXPECT_EQ(r.num_rows(), want["num_rows"].get<int64_t>());
  EXPECT_EQ(r.num_row_groups(), want["num_row_groups"].get<int>());
  for (const auto& [name, values] : want["columns"].items()) {
    SCOPED_TRACE("column " + name);
    const auto idx = r.find(name);
    ASSERT_TRUE(idx.has_value()) << "no column " << name;
    const Column c = r.read_column(*idx);
    ASSERT_EQ(c.rows(), values.size());
    for (std::size_t row = 0; row < values.size(); ++row) {
      const bool row_ok = c.row_valid.empty() || c.row_valid[row] != 0;
      const json& v = values[row];
      if (!c.list) {
        ASSERT_TRUE(value_is(c, row, row_ok, v)) << "row " << row;
        continue;
      }
      if (v.is_null()) {
        ASSERT_FALSE(row_ok) << "row " << row << ": a list where null was written";
        continue;
      }
      ASSERT_TRUE(row_ok) << "row " << row << ": null where a list was written";
      const auto b = static_cast<std::size_t>(c.offsets[row]);
      const auto e = static_cast<std::size_t>(c.offsets[row + 1]);
      ASSERT_EQ(e - b, v.size()) << "row " << row;
      for (std::size_t k = b; k < e; ++k) {
        const bool el_ok = c.element_valid.empty() || c.element_valid[k] != 0;
        ASSERT_TRUE(value_is(c, k, el_ok, v[k - b])) << "row " << row << " element " << k - b;
      }
    }
  }
}

class ParquetInterop : public ::testing::Test {
 protected:
  void SetUp() override { OPENMASTER_REQUIRE_TOOL(prepare_node()); }
  test_tools::ShellResult node(const std::string& args) {
    return test_tools::shell("cd '" + kJsDir.string() + "' && node " + args);
  }
};

TEST_F(ParquetInterop, OpenHShapedDatasetsOfIndependentWritersReadValueForValue) {
  for (const std::string layout : {"v2.1", "v3.0"}) {
    const fs::path dir = scratch("write_" + layout);
    const auto w = node("write_dataset.mjs '" + dir.string() + "' --layout " + layout);
    ASSERT_EQ(w.exit_code, 0) << w.output;
    const json expected = load_json(dir / "expected.json");
    ASSERT_GE(expected["files"].size(), 7u);
    std::set<std::string> codecs, encodings;
    bool v2_pages = false;
    for (const auto& [rel, want] : expected["files"].items()) {
      expect_file(dir / rel, want, layout + " " + rel);
      const Reader r = Reader::open((dir / rel).string());
      for (int g = 0; g < r.num_row_groups(); ++g) {
        for (const ColumnChunkInfo& c : r.row_group(g).columns) {
          codecs.insert(codec_name(c.codec));
          encodings.insert(c.encodings.begin(), c.encodings.end());
        }
      }
      v2_pages = v2_pages || want.value("variant", "") == "B";
    }
    // What the files covered (from their footers, as this reader saw them).
    EXPECT_EQ(codecs, (std::set<std::string>{"UNCOMPRESSED", "SNAPPY", "GZIP", "ZSTD"}));
    EXPECT_TRUE(encodings.count("RLE_DICTIONARY") == 1 && encodings.count("PLAIN_DICTIONARY") == 1)
        << layout;
    EXPECT_TRUE(v2_pages);
    fs::remove_all(dir);
  }
}

TEST_F(ParquetInterop, AnEncodingThisReaderDoesNotDecodeIsNamedNotMisread) {
  // Variant X: int64 columns in DELTA_BINARY_PACKED (a writer asked for it; pyarrow's defaults
  // never do).
  const fs::path dir = scratch("delta");
  const auto w = node("write_dataset.mjs '" + dir.string() + "' --episodes 1 --variants X");
  ASSERT_EQ(w.exit_code, 0) << w.output;
  const fs::path file = dir / "data/chunk-000/episode_000000.parquet";
  const Reader r = Reader::open(file.string());
  try {
    (void)r.read_column(*r.find("frame_index"));
    FAIL() << "DELTA_BINARY_PACKED decoded";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("parquet " + file.string() + ": row group 0, column 'frame_index', page 0"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("values in DELTA_BINARY_PACKED"), std::string::npos) << m;
  }
  fs::remove_all(dir);
}

TEST_F(ParquetInterop, BrokenCopiesOfAnIndependentWritersFileAreRefusedSayingWhat) {
  const fs::path dir = scratch("malformed");
  const auto w = node("write_malformed.mjs '" + dir.string() + "'");
  ASSERT_EQ(w.exit_code, 0) << w.output;
  const json m = load_json(dir / "malformed.json");
  int broken = 0;
  for (const auto& [name, e] : m["files"].items()) {
    const fs::path file = dir / name;
    std::string error;
    try {
      const Reader r = Reader::open(file.string());
      for (int g = 0; g < r.num_row_groups(); ++g) {
        for (std::size_t c = 0; c < r.columns().size(); ++c)
          (void)r.read_column(g, static_cast<int>(c));
      }
    } catch (const Error& ex) {
      error = ex.what();
    }
    std::printf("  %-40s %s\n", name.c_str(), error.empty() ? "read" : error.c_str());
    if (e["expect"] == "ok") {
      EXPECT_EQ(error, "") << name;
      continue;
    }
    ++broken;
    EXPECT_NE(error, "") << name << ": " << e["what"].get<std::string>();
    EXPECT_EQ(error.rfind("parquet " + file.string() + ": ", 0), 0u) << error;
  }
  EXPECT_GE(broken, 10);
  fs::remove_all(dir);
}

// A table of our writer's (flat and list columns, nulls, empty lists, strings, booleans).
struct OurFile {
  std::vector<ColumnSpec> schema;
  std::vector<Column> columns;
};

OurFile our_table(std::size_t rows) {
  OurFile t;
  t.schema = {{"timestamp", Type::kFloat},
              {"index", Type::kInt64},
              {"task_index", Type::kInt64},
              {"ok", Type::kBoolean},
              {"count", Type::kInt32, false, true},
              {"value", Type::kDouble, false, true},
              {"task", Type::kByteArray, false, false, true},
              {"action", Type::kFloat, true},
              {"observation.state", Type::kDouble, true, true}};
  Column ts = make_column(Type::kFloat), ix = make_column(Type::kInt64),
         tk = make_column(Type::kInt64), ok = make_column(Type::kBoolean),
         ct = make_column(Type::kInt32), va = make_column(Type::kDouble),
         task = make_column(Type::kByteArray), ac = make_column(Type::kFloat, true),
         st = make_column(Type::kDouble, true);
  for (std::size_t r = 0; r < rows; ++r) {
    ts.f32.push_back(static_cast<float>(r) / 60.0F);
    ix.i64.push_back(static_cast<int64_t>(r) + 1'000'000'000'000LL);
    tk.i64.push_back(static_cast<int64_t>(r / 50));
    ok.b.push_back(r % 3 == 0 ? 1 : 0);
    ct.i32.push_back(static_cast<int32_t>(r % 7) - 3);
    ct.row_valid.push_back(r % 9 == 4 ? 0 : 1);
    va.f64.push_back(std::sin(0.01 * static_cast<double>(r)) * 1e-3);
    va.row_valid.push_back(r % 13 == 0 ? 0 : 1);
    task.bytes.push_back(r % 2 == 0 ? "suturing" : "knot tying \xe2\x9c\x93");
    std::vector<float> a(r % 11 == 3 ? 0 : 8);
    for (std::size_t k = 0; k < a.size(); ++k) {
      a[k] = static_cast<float>(std::cos(0.1 * static_cast<double>(r + k)));
    }
    append_row(ac, a);
    std::vector<double> s(r % 17 == 5 ? 0 : 3);
    for (std::size_t k = 0; k < s.size(); ++k) s[k] = static_cast<double>(r) * 0.5 + k;
    append_row(st, s);
    st.row_valid.push_back(r % 19 == 7 ? 0 : 1);
  }
  t.columns = {ts, ix, tk, ok, ct, va, task, ac, st};
  return t;
}

// Column c of our table as the JSON values read_parquet.mjs prints.
json as_json(const Column& c, std::size_t row, std::size_t k, bool list) {
  const bool valid = list ? true : (c.row_valid.empty() || c.row_valid[row] != 0);
  if (!valid) return nullptr;
  switch (c.type) {
    case Type::kBoolean:
      return c.b[k] != 0;
    case Type::kInt32:
      return c.i32[k];
    case Type::kInt64:
      return c.i64[k];
    case Type::kFloat:
      return static_cast<double>(c.f32[k]);
    case Type::kDouble:
      return c.f64[k];
    case Type::kByteArray:
      return c.bytes[k];
  }
  return nullptr;
}

TEST_F(ParquetInterop, OurFilesReadBackInAnIndependentReaderValueForValue) {
  const OurFile t = our_table(1200);
  const fs::path dir = scratch("ours");
  struct V {
    Codec codec;
    int page;
    bool dict;
  };
  for (const V v : {V{Codec::kSnappy, 1, true}, V{Codec::kZstd, 2, true},
                    V{Codec::kUncompressed, 1, false}, V{Codec::kGzip, 2, false}}) {
    const std::string name = std::string(codec_name(v.codec)) + "_v" + std::to_string(v.page) +
                             (v.dict ? "_dict" : "_plain") + ".parquet";
    SCOPED_TRACE(name);
    WriterOptions opt;
    opt.codec = v.codec;
    opt.data_page_version = v.page;
    opt.dictionary = v.dict;
    opt.page_values = 500;
    const fs::path file = dir / name;
    {
      Writer w(file.string(), t.schema, opt);
      // Row groups of 500, 500 and 200 rows.
      for (std::size_t r0 = 0; r0 < 1200; r0 += 500) {
        const std::size_t r1 = std::min<std::size_t>(r0 + 500, 1200);
        std::vector<Column> rg;
        for (const Column& c : t.columns) {
          Column s = make_column(c.type, c.list);
          if (!c.row_valid.empty())
            s.row_valid.assign(c.row_valid.begin() + r0, c.row_valid.begin() + r1);
          for (std::size_t r = r0; r < r1; ++r) {
            const std::size_t b = c.list ? static_cast<std::size_t>(c.offsets[r]) : r;
            const std::size_t e = c.list ? static_cast<std::size_t>(c.offsets[r + 1]) : r + 1;
            for (std::size_t k = b; k < e; ++k) {
              switch (c.type) {
                case Type::kBoolean:
                  s.b.push_back(c.b[k]);
                  break;
                case Type::kInt32:
                  s.i32.push_back(c.i32[k]);
                  break;
                case Type::kInt64:
                  s.i64.push_back(c.i64[k]);
                  break;
                case Type::kFloat:
                  s.f32.push_back(c.f32[k]);
                  break;
                case Type::kDouble:
                  s.f64.push_back(c.f64[k]);
                  break;
                case Type::kByteArray:
                  s.bytes.push_back(c.bytes[k]);
                  break;
              }
            }
            if (c.list) s.offsets.push_back(static_cast<int64_t>(s.values()));
          }
          rg.push_back(std::move(s));
        }
        w.write_row_group(rg);
      }
      w.set_metadata("huggingface", R"({"info":{"features":{}}})");
      w.finish();
    }
    // stdout only: the JSON (a failure's message goes to stderr, kept beside the file).
    const auto out = node("read_parquet.mjs '" + file.string() + "' 2>'" + file.string() + ".err'");
    ASSERT_EQ(out.exit_code, 0) << out.output
                                << test_tools::shell("cat '" + file.string() + ".err'").output;
    const json got = json::parse(out.output);
    EXPECT_EQ(got["num_rows"], 1200);
    ASSERT_EQ(got["row_groups"].size(), 3u);
    EXPECT_EQ(got["row_groups"][2]["num_rows"], 200);
    EXPECT_EQ(got["key_value_metadata"]["huggingface"], R"({"info":{"features":{}}})");
    for (std::size_t c = 0; c < t.schema.size(); ++c) {
      const Column& col = t.columns[c];
      const json& values = got["columns"][t.schema[c].name];
      ASSERT_EQ(values.size(), 1200u) << t.schema[c].name;
      for (std::size_t r = 0; r < 1200; ++r) {
        const json& val = values[r];
        if (!col.list) {
          ASSERT_EQ(val, as_json(col, r, r, false)) << t.schema[c].name << " row " << r;
          continue;
        }
        const bool row_ok = col.row_valid.empty() || col.row_valid[r] != 0;
        if (!row_ok) {
          ASSERT_TRUE(val.is_null()) << t.schema[c].name << " row " << r;
          continue;
        }
        json list = json::array();
        for (auto k = static_cast<std::size_t>(col.offsets[r]);
             k < static_cast<std::size_t>(col.offsets[r + 1]); ++k) {
          list.push_back(as_json(col, r, k, true));
        }
        ASSERT_EQ(val, list) << t.schema[c].name << " row " << r;
      }
      // The footer as hyparquet read it: codec, the dictionary, chunk statistics.
      const json& chunk = got["row_groups"][0]["columns"][c];
      EXPECT_EQ(chunk["codec"], codec_name(v.codec)) << t.schema[c].name;
      const auto& enc = chunk["encodings"];
      const bool has_dict = std::find(enc.begin(), enc.end(), "RLE_DICTIONARY") != enc.end();
      if (t.schema[c].name == "task_index" || t.schema[c].name == "task") {
        EXPECT_EQ(has_dict, v.dict) << t.schema[c].name;
      }
    }
    const json& idx_stats = got["row_groups"][1]["columns"][1]["statistics"];
    EXPECT_EQ(idx_stats["min_value"], 1'000'000'000'500LL) << idx_stats.dump();
    EXPECT_EQ(idx_stats["max_value"], 1'000'000'000'999LL) << idx_stats.dump();
    EXPECT_EQ(got["row_groups"][0]["columns"][4]["statistics"]["null_count"],
              std::count(t.columns[4].row_valid.begin(), t.columns[4].row_valid.begin() + 500, 0));
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace openmaster::dataset::parquet
