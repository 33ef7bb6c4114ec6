#include "record/mcap_reader.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "record/crc32.hpp"
#include "record/mcap_io.hpp"

namespace openmaster::record {

using mcap_io::In;

namespace {

// Largest decompressed chunk the reader accepts. A chunk's uncompressed size comes from the file,
// so it is checked before anything is allocated for it (writers use chunks of a few MiB).
constexpr uint64_t kMaxChunkBytes = uint64_t{256} << 20;

// The declared size is within the limit and, where the zstd frame records its content size,
// equal to it (a frame without one is decompressed into the declared size and checked after).
bool zstd_size_plausible(std::span<const uint8_t> frame, uint64_t declared) {
  if (declared > kMaxChunkBytes) return false;
  const unsigned long long content = ZSTD_getFrameContentSize(frame.data(), frame.size());
  return content == ZSTD_CONTENTSIZE_UNKNOWN || content == declared;
}

const char* record_name(uint8_t opcode) {
  switch (opcode) {
    case op::kHeader:
      return "Header";
    case op::kFooter:
      return "Footer";
    case op::kSchema:
      return "Schema";
    case op::kChannel:
      return "Channel";
    case op::kMessage:
      return "Message";
    case op::kChunk:
      return "Chunk";
    case op::kMessageIndex:
      return "Message Index";
    case op::kChunkIndex:
      return "Chunk Index";
    case op::kAttachment:
      return "Attachment";
    case op::kAttachmentIndex:
      return "Attachment Index";
    case op::kStatistics:
      return "Statistics";
    case op::kMetadata:
      return "Metadata";
    case op::kMetadataIndex:
      return "Metadata Index";
    case op::kSummaryOffset:
      return "Summary Offset";
    case op::kDataEnd:
      return "Data End";
    default:
      return "unknown";
  }
}

McapStatus make_status(McapError e, uint64_t offset, std::string message) {
  return McapStatus{e, std::move(message), offset};
}

bool parse_schema(std::span<const uint8_t> content, McapSchema& s) {
  In in(content);
  s.id = in.u16();
  s.name = in.str();
  s.encoding = in.str();
  const auto data = in.take(in.u32());
  s.data.assign(reinterpret_cast<const char*>(data.data()), data.size());
  return in.ok() && s.id != 0;
}

bool parse_channel(std::span<const uint8_t> content, McapChannel& c) {
  In in(content);
  c.id = in.u16();
  c.schema_id = in.u16();
  c.topic = in.str();
  c.message_encoding = in.str();
  c.metadata = in.string_map();
  return in.ok();
}

bool parse_message(std::span<const uint8_t> content, McapMessageView& m) {
  In in(content);
  m.channel_id = in.u16();
  m.sequence = in.u32();
  m.log_time_ns = in.u64();
  m.publish_time_ns = in.u64();
  if (!in.ok()) return false;
  m.data = in.take(in.remaining());
  return true;
}

bool parse_metadata(std::span<const uint8_t> content, McapMetadata& m) {
  In in(content);
  m.name = in.str();
  m.metadata = in.string_map();
  return in.ok();
}

bool parse_statistics(std::span<const uint8_t> content, McapStatistics& s) {
  In in(content);
  s.message_count = in.u64();
  s.schema_count = in.u16();
  s.channel_count = in.u32();
  s.attachment_count = in.u32();
  s.metadata_count = in.u32();
  s.chunk_count = in.u32();
  s.message_start_time = in.u64();
  s.message_end_time = in.u64();
  s.channel_message_counts = in.u16_u64_map();
  return in.ok();
}

bool parse_chunk_index(std::span<const uint8_t> content, McapChunkIndex& c) {
  In in(content);
  c.message_start_time = in.u64();
  c.message_end_time = in.u64();
  c.chunk_start_offset = in.u64();
  c.chunk_length = in.u64();
  c.message_index_offsets = in.u16_u64_map();
  c.message_index_length = in.u64();
  c.compression = in.str();
  c.compressed_size = in.u64();
  c.uncompressed_size = in.u64();
  return in.ok();
}

// Walks the records of `bytes`; calls fn(opcode, content, offset_in_bytes) for each complete
// record; returns the offset where it stopped (== bytes.size() when all were complete).
template <typename Fn>
std::size_t for_each_record(std::span<const uint8_t> bytes, Fn&& fn) {
  std::size_t pos = 0;
  while (bytes.size() - pos >= kRecordPrefixSize) {
    In in(bytes.subspan(pos, kRecordPrefixSize));
    const uint8_t opcode = in.u8();
    const uint64_t len = in.u64();
    if (len > bytes.size() - pos - kRecordPrefixSize) break;
    if (!fn(opcode, bytes.subspan(pos + kRecordPrefixSize, static_cast<std::size_t>(len)), pos)) {
      return pos;
    }
    pos += kRecordPrefixSize + static_cast<std::size_t>(len);
  }
  return pos;
}

// One Chunk record of the data section, decompressed and checked: its records when `good`, else
// the first problem (the message without the file name) at the chunk's offset.
struct ChunkOutcome {
  uint64_t pos = 0;  // file offset of the Chunk record
  bool good = false;
  McapError error = McapError::kOk;
  std::string message;
  std::span<const uint8_t> plain;  // into `buffer` (zstd) or into the file (uncompressed)
  std::vector<uint8_t> buffer;
  uint32_t crc_after = 0;  // data-section CRC up to and including this record
};

// Parses, decompresses and checks the chunk record `content` at file offset `pos` into `out`
// (reusing its buffer). A pure function of the bytes: the walk may run it on any thread.
void prepare_chunk(std::span<const uint8_t> content, uint64_t pos, ChunkOutcome& out) {
  out.pos = pos;
  out.good = false;
  out.error = McapError::kOk;
  out.message.clear();
  out.plain = {};
  const auto fail = [&](McapError e, std::string message) {
    out.error = e;
    out.message = std::move(message);
  };
  const std::string at = std::to_string(pos);
  In in(content);
  in.u64();  // message_start_time
  in.u64();  // message_end_time
  const uint64_t usize = in.u64();
  const uint32_t ucrc = in.u32();
  const std::string compression = in.str();
  const auto records = in.take(in.u64());
  if (!in.ok()) return fail(McapError::kMalformed, "bad Chunk record at offset " + at);
  if (compression.empty()) {
    out.plain = records;
  } else if (compression == "zstd" && !zstd_size_plausible(records, usize)) {
    return fail(McapError::kMalformed,
                "chunk at offset " + at + " declares " + std::to_string(usize) +
                    " uncompressed bytes, which its zstd frame contradicts or which exceed the " +
                    std::to_string(kMaxChunkBytes) + "-byte chunk limit");
  } else if (compression == "zstd") {
    out.buffer.resize(static_cast<std::size_t>(usize));
    const std::size_t n =
        ZSTD_decompress(out.buffer.data(), out.buffer.size(), records.data(), records.size());
    if (ZSTD_isError(n) != 0U || n != usize) {
      return fail(McapError::kMalformed,
                  "chunk at offset " + at + " does not decompress to its size");
    }
    out.plain = out.buffer;
  } else {
    return fail(McapError::kUnsupported,
                "chunk at offset " + at + " uses unsupported compression '" + compression + "'");
  }
  if (out.plain.size() != usize) {
    return fail(McapError::kMalformed, "chunk at offset " + at + " size mismatch");
  }
  if (ucrc != 0 && crc32(out.plain) != ucrc) {
    return fail(McapError::kCrcMismatch, "chunk CRC mismatch at offset " + at);
  }
  out.good = true;
}

// Walks the data section on a thread of its own, up to `depth` chunks ahead of the consumer:
// every record's bytes into the data-section CRC, every Chunk record through prepare_chunk().
// It stops where the consumer's walk stops (a record cut short, Data End, Footer), so the two
// meet the same chunks in the same order; next() hands them over in that order.
class ChunkPrefetcher {
 public:
  ChunkPrefetcher(std::span<const uint8_t> file, uint64_t data_start, std::size_t depth)
      : file_(file), data_start_(data_start), depth_(depth) {
    thread_ = std::thread([this] { walk(); });
  }
  ~ChunkPrefetcher() {
    {
      const std::lock_guard lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  ChunkPrefetcher(const ChunkPrefetcher&) = delete;
  ChunkPrefetcher& operator=(const ChunkPrefetcher&) = delete;

  // The next chunk of the walk (the previous one goes back to the pool); nullptr when the walk
  // has no more (only if the consumer's walk disagreed with this one).
  ChunkOutcome* next() {
    std::unique_lock lock(mutex_);
    if (current_) free_.push_back(std::move(current_));
    changed_.notify_all();
    changed_.wait(lock, [&] { return !ready_.empty() || done_; });
    if (ready_.empty()) return nullptr;
    current_ = std::move(ready_.front());
    ready_.erase(ready_.begin());
    return current_.get();
  }

 private:
  void walk() {
    uint64_t pos = data_start_;
    uint32_t crc = crc32(file_.first(static_cast<std::size_t>(data_start_)));
    const uint64_t size = file_.size();
    while (size - pos >= kRecordPrefixSize) {
      In prefix(file_.subspan(static_cast<std::size_t>(pos), kRecordPrefixSize));
      const uint8_t code = prefix.u8();
      const uint64_t len = prefix.u64();
      if (len > size - pos - kRecordPrefixSize || code == op::kDataEnd || code == op::kFooter) {
        break;
      }
      crc = crc32_update(crc, file_.subspan(static_cast<std::size_t>(pos),
                                            static_cast<std::size_t>(kRecordPrefixSize + len)));
      if (code == op::kChunk) {
        std::unique_ptr<ChunkOutcome> out = take_free();
        if (!out) break;  // stopped
        prepare_chunk(file_.subspan(static_cast<std::size_t>(pos + kRecordPrefixSize),
                                    static_cast<std::size_t>(len)),
                      pos, *out);
        out->crc_after = crc;
        {
          const std::lock_guard lock(mutex_);
          ready_.push_back(std::move(out));
        }
        changed_.notify_all();
      }
      pos += kRecordPrefixSize + len;
    }
    {
      const std::lock_guard lock(mutex_);
      done_ = true;
    }
    changed_.notify_all();
  }

  // An outcome to fill, once fewer than `depth` wait for the consumer; nullptr when stopped.
  std::unique_ptr<ChunkOutcome> take_free() {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return stop_ || ready_.size() < depth_; });
    if (stop_) return nullptr;
    if (free_.empty()) return std::make_unique<ChunkOutcome>();
    std::unique_ptr<ChunkOutcome> out = std::move(free_.back());
    free_.pop_back();
    return out;
  }

  std::span<const uint8_t> file_;
  uint64_t data_start_;
  std::size_t depth_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::unique_ptr<ChunkOutcome>> ready_;  // in file order
  std::vector<std::unique_ptr<ChunkOutcome>> free_;
  std::unique_ptr<ChunkOutcome> current_;  // held by the consumer
  bool stop_ = false;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace

const char* mcap_error_name(McapError e) {
  switch (e) {
    case McapError::kOk:
      return "ok";
    case McapError::kIoError:
      return "i/o error";
    case McapError::kNotMcap:
      return "not an MCAP file";
    case McapError::kTruncated:
      return "truncated";
    case McapError::kCrcMismatch:
      return "CRC mismatch";
    case McapError::kMalformed:
      return "malformed";
    case McapError::kUnsupported:
      return "unsupported";
  }
  return "?";
}

McapReader::~McapReader() { close(); }

void McapReader::close() {
  if (map_ != nullptr) ::munmap(const_cast<uint8_t*>(map_), static_cast<std::size_t>(size_));
  map_ = nullptr;
  size_ = 0;
}

const McapChannel* McapReader::channel_by_topic(std::string_view topic) const {
  for (const auto& [id, c] : channels_) {
    if (c.topic == topic) return &c;
  }
  return nullptr;
}

const McapSchema* McapReader::schema_of(uint16_t channel_id) const {
  const auto c = channels_.find(channel_id);
  if (c == channels_.end()) return nullptr;
  const auto s = schemas_.find(c->second.schema_id);
  return s == schemas_.end() ? nullptr : &s->second;
}

McapStatus McapReader::open(const std::filesystem::path& path) {
  close();
  profile_.clear();
  library_.clear();
  data_start_ = 0;
  has_summary_ = false;
  summary_status_ = {};
  open_scan_.reset();
  schemas_.clear();
  channels_.clear();
  statistics_ = {};
  metadata_.clear();
  chunk_indexes_.clear();
  path_ = path;
  const std::string where = path.string();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return make_status(McapError::kIoError, 0,
                       "cannot open " + where + ": " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const std::string err = std::strerror(errno);
    ::close(fd);
    return make_status(McapError::kIoError, 0, "cannot stat " + where + ": " + err);
  }
  const auto size = static_cast<uint64_t>(st.st_size);
  if (size < kMcapMagic.size()) {
    ::close(fd);
    return make_status(McapError::kNotMcap, 0,
                       where + " is not an MCAP file: " + std::to_string(size) +
                           " bytes, shorter than the 8-byte MCAP magic");
  }
  void* m = ::mmap(nullptr, static_cast<std::size_t>(size), PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (m == MAP_FAILED) {
    return make_status(McapError::kIoError, 0, "cannot map " + where + ": " + std::strerror(errno));
  }
  map_ = static_cast<const uint8_t*>(m);
  size_ = size;
  const std::span<const uint8_t> file(map_, static_cast<std::size_t>(size_));

  if (!std::equal(kMcapMagic.begin(), kMcapMagic.end(), file.begin())) {
    char got[64];
    std::snprintf(got, sizeof got, "%02X %02X %02X %02X %02X %02X %02X %02X", file[0], file[1],
                  file[2], file[3], file[4], file[5], file[6], file[7]);
    return make_status(McapError::kNotMcap, 0,
                       where +
                           " is not an MCAP file: expected magic 89 4D 43 41 50 30 0D 0A, "
                           "found " +
                           got);
  }
  {
    const auto rest = file.subspan(kMcapMagic.size());
    In in(rest);
    const uint8_t opcode = in.u8();
    const uint64_t len = in.u64();
    if (!in.ok() || opcode != op::kHeader || len > in.remaining()) {
      return make_status(McapError::kMalformed, kMcapMagic.size(),
                         where + ": no complete Header record after the magic (offset 8)");
    }
    In h(in.take(len));
    profile_ = h.str();
    library_ = h.str();
    if (!h.ok()) {
      return make_status(McapError::kMalformed, kMcapMagic.size(),
                         where + ": Header record at offset 8 does not parse");
    }
    data_start_ = kMcapMagic.size() + kRecordPrefixSize + len;
  }

  summary_status_ = read_summary();
  if (!has_summary_) {
    Collected c;
    open_scan_ = scan(nullptr, &c, McapReadOptions{});
    schemas_ = std::move(c.schemas);
    channels_ = std::move(c.channels);
    statistics_ = c.statistics;
    metadata_ = std::move(c.metadata);
    chunk_indexes_.clear();
  }
  return {};
}

McapStatus McapReader::read_summary() {
  const std::span<const uint8_t> file(map_, static_cast<std::size_t>(size_));
  const std::string where = path_.string();
  if (size_ < data_start_ + kDataEndRecordSize + kFooterRecordSize + kMcapMagic.size() ||
      !std::equal(kMcapMagic.begin(), kMcapMagic.end(), file.end() - 8)) {
    return make_status(McapError::kTruncated, size_,
                       where +
                           ": no footer and closing magic at the end (file cut short or "
                           "still being written); scanning the data section");
  }
  const uint64_t footer_at = size_ - kMcapMagic.size() - kFooterRecordSize;
  In f(file.subspan(static_cast<std::size_t>(footer_at), kFooterRecordSize));
  const uint8_t opcode = f.u8();
  const uint64_t len = f.u64();
  const uint64_t summary_start = f.u64();
  const uint64_t summary_offset_start = f.u64();
  const uint32_t summary_crc = f.u32();
  if (opcode != op::kFooter || len != 20) {
    return make_status(McapError::kMalformed, footer_at,
                       where + ": no Footer record before the closing magic");
  }
  if (summary_start == 0) {
    return make_status(McapError::kMalformed, footer_at,
                       where + ": file has no summary section; scanning the data section");
  }
  if (summary_start < data_start_ + kDataEndRecordSize || summary_start > footer_at ||
      (summary_offset_start != 0 &&
       (summary_offset_start < summary_start || summary_offset_start > footer_at))) {
    return make_status(McapError::kMalformed, footer_at,
                       where + ": footer points outside the file (summary_start " +
                           std::to_string(summary_start) + ")");
  }
  const uint64_t data_end_at = summary_start - kDataEndRecordSize;
  if (file[static_cast<std::size_t>(data_end_at)] != op::kDataEnd) {
    return make_status(McapError::kMalformed, data_end_at,
                       where + ": no Data End record just before the summary");
  }
  if (summary_crc != 0) {
    const auto covered = file.subspan(static_cast<std::size_t>(summary_start),
                                      static_cast<std::size_t>(footer_at + 25 - summary_start));
    const uint32_t crc = crc32(covered);
    if (crc != summary_crc) {
      return make_status(McapError::kCrcMismatch, summary_start,
                         where + ": summary CRC mismatch (computed " + std::to_string(crc) +
                             ", footer says " + std::to_string(summary_crc) + ")");
    }
  }
  const uint64_t summary_end = summary_offset_start != 0 ? summary_offset_start : footer_at;
  const auto summary = file.subspan(static_cast<std::size_t>(summary_start),
                                    static_cast<std::size_t>(summary_end - summary_start));
  std::map<uint16_t, McapSchema> schemas;
  std::map<uint16_t, McapChannel> channels;
  std::vector<McapChunkIndex> chunks;
  std::optional<McapStatistics> stats;
  std::vector<std::pair<uint64_t, uint64_t>> metadata_at;
  McapStatus bad;
  const std::size_t stop = for_each_record(summary, [&](uint8_t code, auto content, std::size_t) {
    bool ok = true;
    switch (code) {
      case op::kSchema: {
        McapSchema s;
        ok = parse_schema(content, s);
        schemas[s.id] = std::move(s);
        break;
      }
      case op::kChannel: {
        McapChannel c;
        ok = parse_channel(content, c);
        channels[c.id] = std::move(c);
        break;
      }
      case op::kStatistics: {
        McapStatistics s;
        ok = parse_statistics(content, s) && !stats.has_value();
        stats = s;
        break;
      }
      case op::kChunkIndex: {
        McapChunkIndex c;
        ok = parse_chunk_index(content, c) && c.chunk_start_offset + c.chunk_length <= data_end_at;
        chunks.push_back(std::move(c));
        break;
      }
      case op::kMetadataIndex: {
        In in(content);
        const uint64_t off = in.u64();
        const uint64_t length = in.u64();
        ok = in.ok() && off + length <= data_end_at && length >= kRecordPrefixSize;
        metadata_at.emplace_back(off, length);
        break;
      }
      case op::kMessage:
      case op::kChunk:
      case op::kHeader:
      case op::kFooter:
      case op::kDataEnd:
        ok = false;
        break;
      default:
        break;  // attachment indexes, summary offsets, unknown: not needed
    }
    if (!ok) {
      bad =
          make_status(McapError::kMalformed, summary_start,
                      where + ": bad " + std::string(record_name(code)) + " record in the summary");
    }
    return ok;
  });
  if (!bad.ok()) return bad;
  if (stop != summary.size()) {
    return make_status(
        McapError::kMalformed, summary_start + stop,
        where + ": summary record cut short at offset " + std::to_string(summary_start + stop));
  }
  for (const auto& [id, c] : channels) {
    if (c.schema_id != 0 && !schemas.contains(c.schema_id)) {
      return make_status(McapError::kMalformed, summary_start,
                         where + ": channel " + std::to_string(id) + " uses missing schema " +
                             std::to_string(c.schema_id));
    }
  }
  std::vector<McapMetadata> metadata;
  for (const auto& [off, length] : metadata_at) {
    In in(file.subspan(static_cast<std::size_t>(off), static_cast<std::size_t>(length)));
    const uint8_t code = in.u8();
    const uint64_t clen = in.u64();
    McapMetadata md;
    if (code != op::kMetadata || clen + kRecordPrefixSize != length ||
        !parse_metadata(in.take(clen), md)) {
      return make_status(McapError::kMalformed, off,
                         where + ": Metadata Index points to no Metadata record");
    }
    metadata.push_back(std::move(md));
  }
  schemas_ = std::move(schemas);
  channels_ = std::move(channels);
  chunk_indexes_ = std::move(chunks);
  metadata_ = std::move(metadata);
  has_summary_ = true;
  if (stats) {
    statistics_ = *stats;
  } else {
    Collected c;
    scan(nullptr, &c, McapReadOptions{});
    statistics_ = c.statistics;
  }
  return {};
}

// The state of one front-to-back pass (McapReader::scan): the channels known so far, the
// statistics, the first problem met, and the records inside the data section and its chunks.
struct McapReader::ScanState {
  ScanState(const McapReader& reader, const MessageCallback* callback, Collected* into)
      : where(reader.path_.string()), on_message(callback), collected(into) {
    for (const auto& [id, c] : reader.channels_) known[id] = 1;
  }

  const std::string where;
  const MessageCallback* on_message;
  Collected* collected;
  McapScanReport report;
  McapStatistics stats;
  // By channel id, read per message (flat: a map lookup per message was a measurable part of
  // reading a long recording): 1 once a Channel record for it was seen; messages per channel.
  std::vector<uint8_t> known = std::vector<uint8_t>(65536, 0);
  std::vector<uint64_t> counts = std::vector<uint64_t>(65536, 0);

  void note(McapError e, uint64_t offset, std::string msg) {
    if (report.status.ok()) report.status = make_status(e, offset, where + ": " + std::move(msg));
  }

  bool deliver(const McapMessageView& m) {
    if (known[m.channel_id] == 0) return false;
    if (stats.message_count == 0) {
      stats.message_start_time = stats.message_end_time = m.log_time_ns;
    } else {
      stats.message_start_time = std::min(stats.message_start_time, m.log_time_ns);
      stats.message_end_time = std::max(stats.message_end_time, m.log_time_ns);
    }
    ++stats.message_count;
    ++counts[m.channel_id];
    ++report.messages;
    if (on_message != nullptr) (*on_message)(m);
    return true;
  }

  // A Schema, Channel or Message record, in the data section or inside a chunk.
  bool handle(uint8_t code, std::span<const uint8_t> content, uint64_t offset,
              uint64_t chunk_offset) {
    switch (code) {
      case op::kSchema: {
        McapSchema s;
        if (!parse_schema(content, s)) {
          note(McapError::kMalformed, offset,
               "bad Schema record at offset " + std::to_string(offset));
          return false;
        }
        if (collected != nullptr) collected->schemas[s.id] = std::move(s);
        return true;
      }
      case op::kChannel: {
        McapChannel c;
        if (!parse_channel(content, c)) {
          note(McapError::kMalformed, offset,
               "bad Channel record at offset " + std::to_string(offset));
          return false;
        }
        known[c.id] = 1;
        if (collected != nullptr) collected->channels[c.id] = std::move(c);
        return true;
      }
      case op::kMessage: {
        McapMessageView m;
        m.chunk_offset = chunk_offset;
        if (!parse_message(content, m)) {
          note(McapError::kMalformed, offset,
               "bad Message record at offset " + std::to_string(offset));
          return false;
        }
        if (!deliver(m)) {
          note(McapError::kMalformed, offset,
               "message on channel " + std::to_string(m.channel_id) +
                   " before any Channel record for it (offset " + std::to_string(offset) + ")");
        }
        return true;
      }
      default:
        return true;
    }
  }

  // The records of the chunk at file offset `pos`, decompressed and checked into `chunk`.
  void chunk_records(const ChunkOutcome& chunk, uint64_t pos) {
    if (!chunk.good) note(chunk.error, pos, chunk.message);
    bool good = chunk.good;
    const std::span<const uint8_t> plain = chunk.plain;
    if (good) {
      const std::size_t end = for_each_record(plain, [&](uint8_t c, auto rc, std::size_t at) {
        if (c != op::kSchema && c != op::kChannel && c != op::kMessage && c < 0x80) {
          note(McapError::kMalformed, pos,
               std::string(record_name(c)) + " record inside the chunk at offset " +
                   std::to_string(pos));
          return false;
        }
        return handle(c, rc, pos + at, pos);
      });
      if (end != plain.size()) {
        good = false;
        note(McapError::kMalformed, pos,
             "chunk at offset " + std::to_string(pos) + " holds a cut record");
      }
    }
    if (good) {
      ++report.chunks;
    } else {
      ++report.bad_chunks;
    }
  }

  // The Data End record at `pos`: its CRC against the data section's, `crc`.
  void data_end(std::span<const uint8_t> content, uint64_t pos, uint32_t crc) {
    In in(content);
    const uint32_t expected = in.u32();
    report.reached_data_end = true;
    if (expected == 0) return;
    if (expected != crc) {
      note(McapError::kCrcMismatch, pos,
           "data section CRC mismatch (computed " + std::to_string(crc) + ", Data End says " +
               std::to_string(expected) + ")");
    } else {
      report.data_crc_checked = true;
    }
  }

  void finish() {
    stats.chunk_count = static_cast<uint32_t>(report.chunks);
    for (std::size_t id = 0; id < counts.size(); ++id) {
      if (counts[id] != 0) stats.channel_message_counts[static_cast<uint16_t>(id)] = counts[id];
    }
    if (collected != nullptr) {
      stats.schema_count = static_cast<uint16_t>(collected->schemas.size());
      stats.channel_count = static_cast<uint32_t>(collected->channels.size());
      stats.metadata_count = static_cast<uint32_t>(collected->metadata.size());
      collected->statistics = stats;
    }
  }
};

McapScanReport McapReader::scan(const MessageCallback* on_message, Collected* collected,
                                const McapReadOptions& options) const {
  ScanState st(*this, on_message, collected);
  McapScanReport& report = st.report;
  const std::span<const uint8_t> file(map_, static_cast<std::size_t>(size_));
  ChunkOutcome inline_chunk;
  std::optional<ChunkPrefetcher> prefetcher;
  if (options.prefetch_chunks > 0) prefetcher.emplace(file, data_start_, options.prefetch_chunks);

  uint64_t pos = data_start_;
  uint32_t crc = crc32(file.subspan(0, static_cast<std::size_t>(data_start_)));
  constexpr uint64_t kReleaseStep = uint64_t{8} << 20;
  const auto page = static_cast<uint64_t>(::sysconf(_SC_PAGESIZE));
  uint64_t released = 0;
  report.valid_end = pos;
  while (true) {
    const uint64_t left = size_ - pos;
    if (left < kRecordPrefixSize) {
      st.note(McapError::kTruncated, pos,
              left == 0 ? "file ends at offset " + std::to_string(pos) + " without Data End"
                        : "file ends inside a record header at offset " + std::to_string(pos));
      break;
    }
    In prefix(file.subspan(static_cast<std::size_t>(pos), kRecordPrefixSize));
    const uint8_t code = prefix.u8();
    const uint64_t len = prefix.u64();
    if (len > left - kRecordPrefixSize) {
      st.note(McapError::kTruncated, pos,
              std::string("file ends inside a ") + record_name(code) + " record at offset " +
                  std::to_string(pos) + " (record needs " +
                  std::to_string(kRecordPrefixSize + len) + " bytes, " + std::to_string(left) +
                  " remain); read " + std::to_string(report.messages) + " messages in " +
                  std::to_string(report.chunks) + " complete chunks before it");
      break;
    }
    const auto content = file.subspan(static_cast<std::size_t>(pos + kRecordPrefixSize),
                                      static_cast<std::size_t>(len));
    const auto whole = file.subspan(static_cast<std::size_t>(pos),
                                    static_cast<std::size_t>(kRecordPrefixSize + len));
    if (code == op::kDataEnd) {
      st.data_end(content, pos, crc);
      report.valid_end = pos + kRecordPrefixSize + len;
      break;
    }
    if (code == op::kFooter) {
      report.valid_end = pos;
      break;
    }
    if (code == op::kChunk) {
      ChunkOutcome* chunk = prefetcher ? prefetcher->next() : nullptr;
      if (chunk == nullptr || chunk->pos != pos) {  // on this thread
        chunk = &inline_chunk;
        prepare_chunk(content, pos, inline_chunk);
        inline_chunk.crc_after = crc32_update(crc, whole);
      }
      st.chunk_records(*chunk, pos);
      crc = chunk->crc_after;
    } else if (code == op::kMetadata) {
      McapMetadata md;
      if (parse_metadata(content, md)) {
        if (collected != nullptr) collected->metadata.push_back(std::move(md));
      } else {
        st.note(McapError::kMalformed, pos, "bad Metadata record at offset " + std::to_string(pos));
      }
    } else {
      st.handle(code, content, pos, 0);
    }
    if (code != op::kChunk) crc = crc32_update(crc, whole);
    pos += kRecordPrefixSize + len;
    report.valid_end = pos;
    // The scan reads the file once, front to back: give back the mapped pages behind it every
    // 8 MiB, so a long recording does not stay resident (a later read faults them in again).
    if (pos - released >= kReleaseStep) {
      const uint64_t upto = pos / page * page;
      (void)::madvise(const_cast<uint8_t*>(map_) + released,
                      static_cast<std::size_t>(upto - released), MADV_DONTNEED);
      released = upto;
    }
  }
  st.finish();
  return report;
}

McapScanReport McapReader::read_messages(const MessageCallback& on_message,
                                         const McapReadOptions& options) const {
  if (map_ == nullptr) {
    McapScanReport r;
    r.status = make_status(McapError::kIoError, 0, "mcap reader: no file open");
    return r;
  }
  return scan(&on_message, nullptr, options);
}

}  // namespace openmaster::record
