#pragma once
// MCAP reader. open() maps the file, checks the magic and reads the summary when the file has
// a valid one (footer, summary CRC, DataEnd) — the fast path. Otherwise (no footer: the writer
// was killed; or a damaged summary) it scans the data section once to collect schemas,
// channels and statistics, and summary_status() says why the summary was not used.
//
// read_messages() walks the data section from the start, decompressing each chunk and checking
// its CRC, and calls back for every message in file order. It stops at the first record that is
// cut short (truncated file) and reports where; a chunk whose CRC does not match is skipped and
// reported; the data-section CRC is checked when Data End is reached. It never throws on bad
// file content: problems are values (McapStatus). Chunks are decompressed and checked on a second
// thread a few chunks ahead of the walk (McapReadOptions); the callback still runs on the calling
// thread, in file order, with the same report as a walk on one thread.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "record/mcap_format.hpp"

namespace openmaster::record {

enum class McapError : uint8_t {
  kOk = 0,
  kIoError,      // cannot open / map the file
  kNotMcap,      // does not start with the MCAP magic
  kTruncated,    // ends inside a record (or before Data End / Footer)
  kCrcMismatch,  // a chunk, the data section or the summary fails its CRC
  kMalformed,    // a record's fields do not parse, or break a format rule
  kUnsupported,  // unknown chunk compression
};
const char* mcap_error_name(McapError e);

struct McapStatus {
  McapError error = McapError::kOk;
  std::string message;  // human-readable, names the file offset
  uint64_t offset = 0;  // file offset the problem was found at
  [[nodiscard]] bool ok() const noexcept { return error == McapError::kOk; }
};

// A message as read. `data` points into the reader's buffers: valid during the callback only.
struct McapMessageView {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0;
  uint64_t publish_time_ns = 0;
  std::span<const uint8_t> data;
  uint64_t chunk_offset = 0;  // file offset of the chunk holding it (0: not chunked)
};

struct McapScanReport {
  McapStatus status;        // first problem met (ok if none)
  uint64_t messages = 0;    // messages delivered
  uint64_t chunks = 0;      // chunks read completely and with a matching CRC
  uint64_t bad_chunks = 0;  // chunks skipped (CRC mismatch, bad compression, malformed)
  uint64_t valid_end = 0;   // file offset after the last complete record read
  bool reached_data_end = false;
  bool data_crc_checked = false;  // DataEnd held a non-zero CRC and it matched
};

struct McapReadOptions {
  // Chunks decompressed and CRC-checked ahead of the walk on a second thread (each holds one
  // decompressed chunk); 0 does everything on the calling thread.
  std::size_t prefetch_chunks = 2;
};

class McapReader {
 public:
  McapReader() = default;
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  // kIoError / kNotMcap / kMalformed (bad Header) are fatal; every other problem leaves the
  // reader usable and is reported by summary_status() / scan_report().
  McapStatus open(const std::filesystem::path& path);

  [[nodiscard]] const std::string& profile() const noexcept { return profile_; }
  [[nodiscard]] const std::string& library() const noexcept { return library_; }
  [[nodiscard]] bool has_summary() const noexcept { return has_summary_; }
  // Why the summary was not used (ok when it was).
  [[nodiscard]] const McapStatus& summary_status() const noexcept { return summary_status_; }
  // Report of the scan open() made when there was no usable summary.
  [[nodiscard]] const std::optional<McapScanReport>& scan_report() const noexcept {
    return open_scan_;
  }

  [[nodiscard]] const std::map<uint16_t, McapSchema>& schemas() const noexcept { return schemas_; }
  [[nodiscard]] const std::map<uint16_t, McapChannel>& channels() const noexcept {
    return channels_;
  }
  [[nodiscard]] const McapChannel* channel_by_topic(std::string_view topic) const;
  [[nodiscard]] const McapSchema* schema_of(uint16_t channel_id) const;
  // From the Statistics record, or computed by the scan.
  [[nodiscard]] const McapStatistics& statistics() const noexcept { return statistics_; }
  [[nodiscard]] const std::vector<McapChunkIndex>& chunk_indexes() const noexcept {
    return chunk_indexes_;
  }
  [[nodiscard]] const std::vector<McapMetadata>& metadata() const noexcept { return metadata_; }
  [[nodiscard]] uint64_t file_size() const noexcept { return size_; }

  using MessageCallback = std::function<void(const McapMessageView&)>;
  McapScanReport read_messages(const MessageCallback& on_message,
                               const McapReadOptions& options = {}) const;

 private:
  struct Collected {
    std::map<uint16_t, McapSchema> schemas;
    std::map<uint16_t, McapChannel> channels;
    McapStatistics statistics;
    std::vector<McapMetadata> metadata;
  };
  struct ScanState;
  McapStatus read_summary();
  McapScanReport scan(const MessageCallback* on_message, Collected* collected,
                      const McapReadOptions& options) const;
  void close();

  const uint8_t* map_ = nullptr;
  uint64_t size_ = 0;
  std::filesystem::path path_;
  std::string profile_, library_;
  uint64_t data_start_ = 0;
  bool has_summary_ = false;
  McapStatus summary_status_;
  std::optional<McapScanReport> open_scan_;
  // Filled from the summary, or by the scan open() makes without one.
  std::map<uint16_t, McapSchema> schemas_;
  std::map<uint16_t, McapChannel> channels_;
  McapStatistics statistics_;
  std::vector<McapMetadata> metadata_;
  std::vector<McapChunkIndex> chunk_indexes_;
};

}  // namespace openmaster::record
