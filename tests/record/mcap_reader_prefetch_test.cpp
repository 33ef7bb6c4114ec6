// The reader's second thread (McapReadOptions::prefetch_chunks) changes nothing a caller sees:
// on an intact file and on damaged copies (a corrupt chunk, cuts inside and between chunks, a bad
// data-section CRC) every prefetch depth delivers the same messages in the same order, with the
// same chunk offsets, and the same report (first problem, its message and offset, counts, where
// the walk stopped, the data-section CRC verdict) as the walk on one thread. A callback that
// throws stops the walk and the exception reaches the caller.

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "mcap_fixture.hpp"
#include "record/mcap_reader.hpp"

namespace openmaster::record {
namespace {

std::vector<uint8_t> slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const std::filesystem::path& p, const std::vector<uint8_t>& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

struct Seen {
  uint16_t channel;
  uint32_t sequence;
  uint64_t log_time_ns;
  uint64_t chunk_offset;
  std::vector<uint8_t> data;
  bool operator==(const Seen&) const = default;
};

struct Walk {
  std::vector<Seen> messages;
  McapScanReport report;
};

Walk walk(const std::filesystem::path& path, std::size_t prefetch) {
  McapReader r;
  const McapStatus st = r.open(path);
  EXPECT_TRUE(st.ok()) << st.message;
  Walk w;
  McapReadOptions o;
  o.prefetch_chunks = prefetch;
  w.report = r.read_messages(
      [&](const McapMessageView& m) {
        w.messages.push_back({m.channel_id, m.sequence, m.log_time_ns, m.chunk_offset,
                              std::vector<uint8_t>(m.data.begin(), m.data.end())});
      },
      o);
  return w;
}

void expect_same_walk(const Walk& a, const Walk& b) {
  EXPECT_EQ(a.report.status.error, b.report.status.error);
  EXPECT_EQ(a.report.status.message, b.report.status.message);
  EXPECT_EQ(a.report.status.offset, b.report.status.offset);
  EXPECT_EQ(a.report.messages, b.report.messages);
  EXPECT_EQ(a.report.chunks, b.report.chunks);
  EXPECT_EQ(a.report.bad_chunks, b.report.bad_chunks);
  EXPECT_EQ(a.report.valid_end, b.report.valid_end);
  EXPECT_EQ(a.report.reached_data_end, b.report.reached_data_end);
  EXPECT_EQ(a.report.data_crc_checked, b.report.data_crc_checked);
  ASSERT_EQ(a.messages.size(), b.messages.size());
  for (std::size_t i = 0; i < a.messages.size(); ++i) {
    ASSERT_TRUE(a.messages[i] == b.messages[i]) << "message " << i;
  }
}

class PrefetchedRead : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    McapWriterOptions o;
    o.chunk_size_bytes = 8 * 1024;  // many chunks: the queue fills and drains many times
    session_ =
        new test::WrittenSession(test::write_session(test::temp_path("prefetch_session"), 6.0, o));
  }
  static void TearDownTestSuite() {
    std::filesystem::remove(session_->path);
    delete session_;
    session_ = nullptr;
  }
  // Every prefetch depth against the walk on one thread, for the file at `path`.
  static void expect_every_depth_same(const std::filesystem::path& path) {
    const Walk one = walk(path, 0);
    for (std::size_t depth : {std::size_t{1}, std::size_t{2}, std::size_t{5}}) {
      SCOPED_TRACE("prefetch depth " + std::to_string(depth));
      expect_same_walk(walk(path, depth), one);
    }
  }
  static test::WrittenSession* session_;
};
test::WrittenSession* PrefetchedRead::session_ = nullptr;

TEST_F(PrefetchedRead, IntactFileGivesEveryMessageInOrderAndChecksTheDataCrc) {
  const Walk w = walk(session_->path, 2);
  EXPECT_TRUE(w.report.status.ok()) << w.report.status.message;
  EXPECT_TRUE(w.report.data_crc_checked);
  EXPECT_GT(w.report.chunks, 20U);
  ASSERT_EQ(w.messages.size(), session_->messages.size());
  for (std::size_t i = 0; i < w.messages.size(); ++i) {
    ASSERT_EQ(w.messages[i].sequence, session_->messages[i].sequence) << i;
    ASSERT_EQ(w.messages[i].data, session_->messages[i].data) << i;
  }
  expect_every_depth_same(session_->path);
}

TEST_F(PrefetchedRead, DamagedCopiesGiveTheSameReportAsOneThread) {
  const auto f = slurp(session_->path);
  const auto& chunks = session_->chunks;
  ASSERT_GT(chunks.size(), 10U);
  const auto path = test::temp_path("prefetch_damaged");
  std::vector<std::pair<std::string, std::vector<uint8_t>>> copies;
  {
    auto c = f;  // a corrupt chunk early and one late: two problems, the first is reported
    c[chunks[2].chunk_start_offset + chunks[2].chunk_length - 30] ^= 0x5A;
    c[chunks[chunks.size() - 3].chunk_start_offset + 40] ^= 0x11;
    copies.emplace_back("two corrupt chunks", c);
  }
  {
    auto c = f;  // a chunk header that does not parse (compression string runs past the record)
    c[chunks[4].chunk_start_offset + 9 + 28] = 0xFF;
    copies.emplace_back("bad chunk header", c);
  }
  for (std::size_t k : {std::size_t{0}, chunks.size() / 2, chunks.size() - 1}) {
    const auto& c = chunks[k];
    for (uint64_t cut : {c.chunk_start_offset + 5, c.chunk_start_offset + c.chunk_length / 2,
                         c.chunk_start_offset + c.chunk_length}) {
      copies.emplace_back("cut at " + std::to_string(cut),
                          std::vector<uint8_t>(f.begin(), f.begin() + static_cast<long>(cut)));
    }
  }
  {
    auto c = f;  // the data-section CRC in Data End no longer matches
    const auto& last = chunks.back();
    const uint64_t data_end =
        last.chunk_start_offset + last.chunk_length + last.message_index_length;
    ASSERT_EQ(c[data_end], 0x0F);
    c[data_end + 9] ^= 0x01;
    copies.emplace_back("bad data-section CRC", c);
  }
  for (const auto& [what, bytes] : copies) {
    SCOPED_TRACE(what);
    spit(path, bytes);
    expect_every_depth_same(path);
  }
  std::filesystem::remove(path);
}

TEST_F(PrefetchedRead, ACallbackThatThrowsStopsTheWalk) {
  McapReader r;
  ASSERT_TRUE(r.open(session_->path).ok());
  std::size_t seen = 0;
  EXPECT_THROW(r.read_messages([&](const McapMessageView&) {
    if (++seen == 500) throw std::runtime_error("stop");
  }),
               std::runtime_error);
  EXPECT_EQ(seen, 500U);
  // The reader is usable afterwards.
  EXPECT_EQ(walk(session_->path, 2).messages.size(), session_->messages.size());
}

}  // namespace
}  // namespace openmaster::record
