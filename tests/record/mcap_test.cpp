#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <zstd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "mcap_fixture.hpp"
#include "record/crc32.hpp"
#include "record/mcap_reader.hpp"
#include "record/mcap_writer.hpp"

namespace openmaster::record {
namespace {

using test::temp_path;
using test::write_session;
using test::WrittenMessage;
using test::WrittenSession;

std::vector<uint8_t> slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const std::filesystem::path& p, std::span<const uint8_t> b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

template <typename T>
T le(const std::vector<uint8_t>& b, std::size_t at) {
  T v{};
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

struct ReadBack {
  std::vector<WrittenMessage> messages;
  std::vector<uint64_t> chunk_of;  // chunk offset of each message
  McapScanReport report;
};

ReadBack read_all(const McapReader& r) {
  ReadBack out;
  out.report = r.read_messages([&](const McapMessageView& m) {
    out.messages.push_back({m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns,
                            std::vector<uint8_t>(m.data.begin(), m.data.end())});
    out.chunk_of.push_back(m.chunk_offset);
  });
  return out;
}

void expect_same(const WrittenMessage& a, const WrittenMessage& b, std::size_t i) {
  ASSERT_EQ(a.channel_id, b.channel_id) << "message " << i;
  ASSERT_EQ(a.sequence, b.sequence) << "message " << i;
  ASSERT_EQ(a.log_time_ns, b.log_time_ns) << "message " << i;
  ASSERT_EQ(a.publish_time_ns, b.publish_time_ns) << "message " << i;
  ASSERT_EQ(a.data, b.data) << "message " << i;
}

McapWriterOptions small_chunks() {
  McapWriterOptions o;
  o.chunk_size_bytes = 16 * 1024;
  return o;
}

class McapSession : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    session_ = new WrittenSession(write_session(temp_path("session"), 10.0, small_chunks()));
  }
  static void TearDownTestSuite() {
    std::filesystem::remove(session_->path);
    delete session_;
    session_ = nullptr;
  }
  static WrittenSession* session_;
};
WrittenSession* McapSession::session_ = nullptr;

TEST_F(McapSession, RoundTripThroughTheSummary) {
  const auto& s = *session_;
  ASSERT_EQ(s.messages.size(), 10U * 200U * 8U);
  ASSERT_GT(s.chunks.size(), 20U);  // many chunks

  McapReader r;
  const auto st = r.open(s.path);
  ASSERT_TRUE(st.ok()) << st.message;
  EXPECT_TRUE(r.has_summary()) << r.summary_status().message;
  EXPECT_EQ(r.profile(), "ros2");
  EXPECT_EQ(r.library(), "openmaster");
  EXPECT_EQ(r.statistics(), s.statistics);
  EXPECT_EQ(r.statistics().message_count, s.messages.size());
  EXPECT_EQ(r.statistics().chunk_count, s.chunks.size());
  EXPECT_EQ(r.chunk_indexes(), s.chunks);
  ASSERT_EQ(r.channels().size(), 8U);
  ASSERT_EQ(r.schemas().size(), 4U);  // PoseStamped, JointState, Joy, MasterState (shared)
  for (const auto& [id, c] : r.channels()) {
    EXPECT_EQ(c.topic, s.topics.at(id - 1U));
    EXPECT_EQ(c.message_encoding, "cdr");
    EXPECT_TRUE(c.metadata.contains("offered_qos_profiles"));
    const McapSchema* schema = r.schema_of(id);
    ASSERT_NE(schema, nullptr);
    EXPECT_EQ(schema->encoding, "ros2msg");
    EXPECT_EQ(schema->data, test::test_catalogue().ros2msg_schema(schema->name));
  }
  EXPECT_EQ(r.channel_by_topic("/left/measured_js")->id, 4);
  ASSERT_EQ(r.metadata().size(), 1U);
  EXPECT_EQ(r.metadata()[0].name, "session");
  EXPECT_EQ(r.metadata()[0].metadata.at("seed"), "42");

  const auto back = read_all(r);
  EXPECT_TRUE(back.report.status.ok()) << back.report.status.message;
  EXPECT_TRUE(back.report.reached_data_end);
  EXPECT_TRUE(back.report.data_crc_checked);
  EXPECT_EQ(back.report.chunks, s.chunks.size());
  EXPECT_EQ(back.report.bad_chunks, 0U);
  ASSERT_EQ(back.messages.size(), s.messages.size());
  for (std::size_t i = 0; i < s.messages.size(); ++i)
    expect_same(back.messages[i], s.messages[i], i);
  // Every message is in a chunk listed by the chunk index.
  std::set<uint64_t> starts;
  for (const auto& c : s.chunks) starts.insert(c.chunk_start_offset);
  for (uint64_t c : back.chunk_of) ASSERT_TRUE(starts.contains(c));
}

// Checks the indexes against the raw bytes, independently of McapReader: every chunk index
// points at a Chunk with those sizes and CRC, and every Message Index entry at a Message record
// of that channel and log time inside the decompressed chunk.
TEST_F(McapSession, ChunkAndMessageIndexesPointAtTheirRecords) {
  const auto& s = *session_;
  const auto f = slurp(s.path);
  uint64_t indexed = 0;
  for (const auto& ci : s.chunks) {
    const std::size_t at = ci.chunk_start_offset;
    ASSERT_EQ(f[at], 0x06);
    ASSERT_EQ(le<uint64_t>(f, at + 1) + 9, ci.chunk_length);
    const uint64_t usize = le<uint64_t>(f, at + 9 + 16);
    const uint32_t ucrc = le<uint32_t>(f, at + 9 + 24);
    const uint32_t clen = le<uint32_t>(f, at + 9 + 28);
    const std::string comp(reinterpret_cast<const char*>(&f[at + 9 + 32]), clen);
    ASSERT_EQ(comp, ci.compression);
    const std::size_t rec_at = at + 9 + 32 + clen + 8;
    const uint64_t rlen = le<uint64_t>(f, at + 9 + 32 + clen);
    ASSERT_EQ(rlen, ci.compressed_size);
    ASSERT_EQ(usize, ci.uncompressed_size);
    std::vector<uint8_t> plain(usize);
    if (comp == "zstd") {
      ASSERT_EQ(ZSTD_decompress(plain.data(), plain.size(), &f[rec_at], rlen), usize);
    } else {
      std::memcpy(plain.data(), &f[rec_at], usize);
    }
    ASSERT_EQ(crc32(plain), ucrc);
    uint64_t index_bytes = 0;
    for (const auto& [channel, off] : ci.message_index_offsets) {
      ASSERT_EQ(f[off], 0x07);
      const uint64_t len = le<uint64_t>(f, off + 1);
      index_bytes += 9 + len;
      ASSERT_EQ(le<uint16_t>(f, off + 9), channel);
      const uint32_t n = le<uint32_t>(f, off + 11) / 16;
      for (uint32_t e = 0; e < n; ++e) {
        const uint64_t t = le<uint64_t>(f, off + 15 + 16 * e);
        const uint64_t o = le<uint64_t>(f, off + 15 + 16 * e + 8);
        ASSERT_LT(o + 31, plain.size());
        ASSERT_EQ(plain[o], 0x05);
        ASSERT_EQ(le<uint16_t>(plain, o + 9), channel);
        ASSERT_EQ(le<uint64_t>(plain, o + 15), t);
        ASSERT_GE(t, ci.message_start_time);
        ASSERT_LE(t, ci.message_end_time);
        ++indexed;
      }
    }
    ASSERT_EQ(index_bytes, ci.message_index_length);
  }
  EXPECT_EQ(indexed, s.messages.size());
  // Footer: summary CRC over summary start … footer fields before the CRC.
  const std::size_t footer = f.size() - 8 - 29;
  ASSERT_EQ(f[footer], 0x02);
  const uint64_t summary_start = le<uint64_t>(f, footer + 9);
  EXPECT_EQ(crc32(std::span<const uint8_t>(f).subspan(summary_start, footer + 25 - summary_start)),
            le<uint32_t>(f, footer + 25));
  // Data End: CRC of every byte before it.
  const std::size_t data_end = summary_start - 13;
  ASSERT_EQ(f[data_end], 0x0F);
  EXPECT_EQ(crc32(std::span<const uint8_t>(f).first(data_end)), le<uint32_t>(f, data_end + 9));
}

TEST_F(McapSession, TruncatedFileReadsUpToTheLastWholeChunk) {
  const auto& s = *session_;
  const auto f = slurp(s.path);
  McapReader full;
  ASSERT_TRUE(full.open(s.path).ok());
  const auto all = read_all(full);

  std::vector<uint64_t> cuts;
  for (std::size_t k : {std::size_t{0}, std::size_t{3}, s.chunks.size() / 2, s.chunks.size() - 1}) {
    const auto& c = s.chunks[k];
    cuts.push_back(c.chunk_start_offset + 5);                   // inside the record header
    cuts.push_back(c.chunk_start_offset + c.chunk_length / 2);  // mid-chunk
    cuts.push_back(c.chunk_start_offset + c.chunk_length - 1);  // one byte short
    cuts.push_back(c.chunk_start_offset + c.chunk_length + 3);  // inside its message index
  }
  cuts.push_back(s.chunks.back().chunk_start_offset + s.chunks.back().chunk_length +
                 s.chunks.back().message_index_length + 6);  // inside Data End
  cuts.push_back(f.size() - 20);                             // inside the footer
  cuts.push_back(s.chunks[0].chunk_start_offset);            // right before the first chunk

  std::map<uint64_t, uint64_t> chunk_end;  // chunk start → end offset
  for (const auto& c : s.chunks)
    chunk_end[c.chunk_start_offset] = c.chunk_start_offset + c.chunk_length;
  const auto path = temp_path("truncated");
  for (uint64_t cut : cuts) {
    SCOPED_TRACE("cut at " + std::to_string(cut) + " of " + std::to_string(f.size()));
    spit(path, std::span<const uint8_t>(f).first(cut));
    std::size_t expected = 0;
    for (std::size_t i = 0; i < all.messages.size(); ++i) {
      if (chunk_end.at(all.chunk_of[i]) <= cut) ++expected;
    }
    McapReader r;
    const auto st = r.open(path);
    ASSERT_TRUE(st.ok()) << st.message;
    EXPECT_FALSE(r.has_summary());
    EXPECT_EQ(r.summary_status().error, McapError::kTruncated);
    // Schemas and channels were written ahead of the chunks: all known from the scan.
    EXPECT_EQ(r.channels().size(), 8U);
    EXPECT_EQ(r.schemas().size(), 4U);
    ASSERT_TRUE(r.scan_report().has_value());
    EXPECT_EQ(r.statistics().message_count, expected);
    const auto back = read_all(r);
    ASSERT_EQ(back.messages.size(), expected);
    for (std::size_t i = 0; i < expected; ++i) expect_same(back.messages[i], all.messages[i], i);
    if (cut < f.size() - 37 - 8 - 100) {
      EXPECT_EQ(back.report.status.error, McapError::kTruncated) << back.report.status.message;
      EXPECT_FALSE(back.report.reached_data_end);
      EXPECT_LE(back.report.valid_end, cut);
      EXPECT_NE(back.report.status.message.find("file ends"), std::string::npos);
    }
  }
  std::filesystem::remove(path);
}

TEST_F(McapSession, CorruptChunkIsSkippedAndReported) {
  const auto& s = *session_;
  auto f = slurp(s.path);
  const auto& c = s.chunks[5];
  f[c.chunk_start_offset + c.chunk_length - 40] ^= 0x5A;  // inside the compressed records
  const auto path = temp_path("corrupt_chunk");
  spit(path, f);
  McapReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_TRUE(r.has_summary());  // the summary CRC covers only the summary
  std::size_t in_chunk = 0;
  McapReader full;
  ASSERT_TRUE(full.open(s.path).ok());
  const auto all = read_all(full);
  for (uint64_t off : all.chunk_of) in_chunk += off == c.chunk_start_offset ? 1 : 0;
  ASSERT_GT(in_chunk, 0U);
  const auto back = read_all(r);
  EXPECT_EQ(back.report.bad_chunks, 1U);
  EXPECT_TRUE(back.report.status.error == McapError::kCrcMismatch ||
              back.report.status.error == McapError::kMalformed)
      << back.report.status.message;
  EXPECT_EQ(back.messages.size(), s.messages.size() - in_chunk);
  EXPECT_TRUE(back.report.reached_data_end);
  EXPECT_FALSE(back.report.data_crc_checked);  // the data section CRC no longer matches
  std::filesystem::remove(path);
}

TEST_F(McapSession, CorruptSummaryFallsBackToTheScan) {
  const auto& s = *session_;
  auto f = slurp(s.path);
  const std::size_t footer = f.size() - 8 - 29;
  const uint64_t summary_start = le<uint64_t>(f, footer + 9);
  f[summary_start + 30] ^= 0x01;
  const auto path = temp_path("corrupt_summary");
  spit(path, f);
  McapReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_FALSE(r.has_summary());
  EXPECT_EQ(r.summary_status().error, McapError::kCrcMismatch) << r.summary_status().message;
  EXPECT_EQ(r.statistics().message_count, s.messages.size());
  EXPECT_EQ(r.statistics().channel_message_counts, s.statistics.channel_message_counts);
  EXPECT_EQ(r.metadata().size(), 1U);
  const auto back = read_all(r);
  EXPECT_TRUE(back.report.status.ok()) << back.report.status.message;
  EXPECT_EQ(back.messages.size(), s.messages.size());
  std::filesystem::remove(path);
}

TEST(McapReader, RejectsNonMcapInputWithAClearError) {
  const auto path = temp_path("not_mcap");
  McapReader r;
  std::ofstream(path) << "stamp_ns,x,y,z\n1,2,3,4\n";
  auto st = r.open(path);
  EXPECT_EQ(st.error, McapError::kNotMcap);
  EXPECT_NE(st.message.find("not an MCAP file"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find(path.string()), std::string::npos);

  std::ofstream(path, std::ios::trunc).flush();  // empty
  st = r.open(path);
  EXPECT_EQ(st.error, McapError::kNotMcap) << st.message;

  std::ofstream(path, std::ios::trunc | std::ios::binary)
      << std::string("\x89MCAP0\r\n", 8) << "xx";
  st = r.open(path);
  EXPECT_EQ(st.error, McapError::kMalformed) << st.message;  // magic but no Header

  st = r.open(path.string() + ".missing");
  EXPECT_EQ(st.error, McapError::kIoError);
  EXPECT_NE(st.message.find(".missing"), std::string::npos);
  const auto report = r.read_messages([](const McapMessageView&) {});
  EXPECT_FALSE(report.status.ok());
  std::filesystem::remove(path);
}

TEST(McapWriter, EmptyRecordingIsValid) {
  const auto path = temp_path("empty");
  {
    McapWriter w(path);
    w.add_ros2_channel("/x", "std_msgs/Header", SchemaCatalogue::standard());
  }
  McapReader r;
  ASSERT_TRUE(r.open(path).ok());
  EXPECT_TRUE(r.has_summary()) << r.summary_status().message;
  EXPECT_EQ(r.statistics().message_count, 0U);
  EXPECT_EQ(r.channels().size(), 1U);
  const auto back = read_all(r);
  EXPECT_TRUE(back.report.status.ok()) << back.report.status.message;
  EXPECT_TRUE(back.report.data_crc_checked);
  std::filesystem::remove(path);
}

TEST(McapWriter, ChunksCloseByDurationAndUncompressedWorks) {
  McapWriterOptions o;
  o.chunk_duration_ns = 100'000'000;  // 100 ms
  o.compression = ChunkCompression::kNone;
  const auto s = write_session(temp_path("duration"), 3.0, o);
  ASSERT_GE(s.chunks.size(), 29U);
  ASSERT_LE(s.chunks.size(), 31U);
  for (const auto& c : s.chunks) {
    EXPECT_LT(c.message_end_time - c.message_start_time, 100'000'000U);
    EXPECT_EQ(c.compression, "");
    EXPECT_EQ(c.compressed_size, c.uncompressed_size);
  }
  McapReader r;
  ASSERT_TRUE(r.open(s.path).ok());
  const auto back = read_all(r);
  EXPECT_TRUE(back.report.status.ok()) << back.report.status.message;
  ASSERT_EQ(back.messages.size(), s.messages.size());
  for (std::size_t i = 0; i < s.messages.size(); ++i)
    expect_same(back.messages[i], s.messages[i], i);
  std::filesystem::remove(s.path);
}

TEST(McapWriter, ZstdShrinksARepetitiveSession) {
  const auto s = write_session(temp_path("zstd"), 5.0, McapWriterOptions{});
  uint64_t c = 0;
  uint64_t u = 0;
  for (const auto& ci : s.chunks) {
    EXPECT_EQ(ci.compression, "zstd");
    c += ci.compressed_size;
    u += ci.uncompressed_size;
  }
  EXPECT_LT(c, u / 2);
  std::filesystem::remove(s.path);
}

TEST(McapWriter, SetupErrorsThrowWithContext) {
  EXPECT_THROW(McapWriter("/nonexistent_dir/x.mcap"), McapWriteError);
  try {
    McapWriter w("/nonexistent_dir/x.mcap");
  } catch (const McapWriteError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent_dir/x.mcap"), std::string::npos);
  }
  const auto path = temp_path("errors");
  McapWriter w(path);
  const uint8_t b[4] = {0, 1, 0, 0};
  EXPECT_THROW(w.write(McapMessage{3, 0, 0, 0, b}), McapWriteError);
  EXPECT_THROW(w.add_channel("/t", "cdr", 9), McapWriteError);
  w.add_channel("/t", "cdr", 0);
  EXPECT_THROW(w.add_channel("/t", "cdr", 0), McapWriteError);
  w.close();
  std::filesystem::remove(path);
}

// A writer process killed with SIGKILL at an arbitrary moment leaves a file readable up to its
// last complete chunk, with every message intact.
TEST(McapWriter, ProcessKilledMidWriteLeavesAReadableFile) {
  const auto path = temp_path("killed");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    McapWriterOptions o;
    o.chunk_size_bytes = 8 * 1024;
    McapWriter w(path, o);
    const uint16_t ch = w.add_channel("/counter", "raw", 0);
    std::vector<uint8_t> payload(100);
    for (uint32_t i = 0;; ++i) {
      for (std::size_t k = 0; k < payload.size(); ++k) payload[k] = static_cast<uint8_t>(i + k);
      w.write(McapMessage{ch, i, i, i, payload});
    }
  }
  for (int spin = 0; spin < 20000; ++spin) {
    std::error_code ec;
    if (std::filesystem::file_size(path, ec) > 300'000 && !ec) break;
    ::usleep(500);
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));

  McapReader r;
  const auto st = r.open(path);
  ASSERT_TRUE(st.ok()) << st.message;
  EXPECT_FALSE(r.has_summary());
  uint32_t next = 0;
  bool intact = true;
  const auto report = r.read_messages([&](const McapMessageView& m) {
    intact = intact && m.sequence == next && m.data.size() == 100 &&
             m.data[7] == static_cast<uint8_t>(next + 7);
    ++next;
  });
  EXPECT_TRUE(intact);
  EXPECT_GT(next, 1000U);
  EXPECT_EQ(report.status.error, McapError::kTruncated) << report.status.message;
  EXPECT_GT(report.chunks, 5U);
  EXPECT_EQ(report.bad_chunks, 0U);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace openmaster::record
