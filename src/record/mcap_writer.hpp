#pragma once
// MCAP writer (synchronous; the Recorder runs one on its own thread). Layout written:
//
//   Magic, Header(profile, library),
//   data section: Schema / Channel / Metadata records as they are added, and Chunks of Message
//     records (zstd unless it does not shrink), each chunk followed by one Message Index per
//     channel it holds; Data End (CRC-32 of every byte from the file start up to Data End),
//   summary: Schemas, Channels, Statistics, Chunk Indexes, Metadata Indexes,
//   Summary Offsets (one per group), Footer (summary CRC), Magic.
//
// Robustness: a chunk and its message indexes are assembled in memory and handed to the kernel in
// one write(), so a process killed at any point leaves a file whose complete chunks are all
// readable (McapReader scans it linearly when the footer is missing). Chunks close when
// their uncompressed size reaches chunk_size_bytes or their time span reaches chunk_duration_ns.
//
// Memory: the writer's memory does not grow with the recording. Each chunk's Chunk Index record
// is serialized when the chunk is written and appended to an anonymous temporary file in the
// recording's directory (O_TMPFILE, or a file unlinked as soon as it is created); close() copies
// those records into the summary. A two-hour session writes thousands of chunks; holding their
// indexes in memory (about 1 KB each with a 22-channel offset map) grew the recorder by megabytes.
//
// Errors (cannot open, disk full, oversized record) throw McapWriteError naming the file.

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "record/mcap_format.hpp"

namespace openmaster::record {

class SchemaCatalogue;

class McapWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class ChunkCompression : uint8_t { kNone = 0, kZstd = 1 };

struct McapWriterOptions {
  std::string profile = "ros2";
  std::string library = "openmaster";
  uint64_t chunk_size_bytes = 1024 * 1024;  // close a chunk at this uncompressed size, bytes
  int64_t chunk_duration_ns = 0;            // also close when log times span this, ns (0: off)
  ChunkCompression compression = ChunkCompression::kZstd;
  int zstd_level = 1;         // zstd compression level (1 fastest … 19); 1: docs/performance.md
  bool fsync_chunks = false;  // fdatasync after each chunk (power-loss safety)

  template <class V>
  void visit(V& v) {
    v("profile", profile);
    v("library", library);
    v("chunk_size_bytes", chunk_size_bytes);
    v("chunk_duration_ns", chunk_duration_ns);
    v.choice("compression", compression,
             {{"none", ChunkCompression::kNone}, {"zstd", ChunkCompression::kZstd}});
    v("zstd_level", zstd_level);
    v("fsync_chunks", fsync_chunks);
  }
};

// One message to write. `data` is the serialized payload (for cdr: header included).
struct McapMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time_ns = 0;
  uint64_t publish_time_ns = 0;
  std::span<const uint8_t> data;
};

// QoS written to `offered_qos_profiles` for ros2 channels (ROS 2 enum values).
struct Ros2Qos {
  int history = 1;      // 1 keep last, 2 keep all
  int depth = 10;       // history depth
  int reliability = 1;  // 1 reliable, 2 best effort
  int durability = 2;   // 1 transient local, 2 volatile
};
// The YAML list rosbag2 expects in channel metadata `offered_qos_profiles`.
std::string offered_qos_profiles_yaml(const Ros2Qos& qos);

class McapWriter {
 public:
  McapWriter() = default;
  explicit McapWriter(const std::filesystem::path& path, McapWriterOptions options = {}) {
    open(path, std::move(options));
  }
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Creates/truncates `path`, writes magic and Header. Throws McapWriteError.
  void open(const std::filesystem::path& path, McapWriterOptions options = {});
  [[nodiscard]] bool is_open() const noexcept { return fd_ >= 0; }

  // Registers a schema; returns its id (1, 2, …). Identical (name, encoding, data) returns the
  // existing id.
  uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  // Registers a channel; returns its id (1, 2, …). schema_id 0 means schemaless. Throws if the
  // schema id is unknown or the topic already has a channel.
  uint16_t add_channel(std::string_view topic, std::string_view message_encoding,
                       uint16_t schema_id, const StringMap& metadata = {});
  // ros2 convenience: schema `type` (encoding ros2msg, text from the catalogue), channel with
  // message encoding cdr and offered_qos_profiles metadata.
  uint16_t add_ros2_channel(std::string_view topic, std::string_view type,
                            const SchemaCatalogue& catalogue, const Ros2Qos& qos = {});
  // A Metadata record (e.g. session seed, scenario), indexed in the summary.
  void add_metadata(std::string_view name, const StringMap& metadata);

  // Appends a message to the open chunk; writes the chunk when it is full. Throws on an unknown
  // channel or an I/O error.
  void write(const McapMessage& message);
  // Writes the open chunk now (e.g. on a timer, so a crash loses at most that much).
  void flush();
  // Closes the data section, writes the summary and footer, closes the file. Idempotent. The
  // destructor calls it (and swallows errors); call it explicitly to see them.
  void close();

  [[nodiscard]] const McapStatistics& statistics() const noexcept { return stats_; }
  // The index of the chunk written last (valid once statistics().chunk_count > 0).
  [[nodiscard]] const McapChunkIndex& last_chunk_index() const noexcept { return last_chunk_; }
  [[nodiscard]] uint64_t bytes_written() const noexcept { return offset_; }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return path_; }

 private:
  void write_out(std::span<const uint8_t> bytes);
  void write_chunk();
  void open_index_spill();
  void close_index_spill() noexcept;

  std::filesystem::path path_;
  McapWriterOptions options_;
  int fd_ = -1;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;
  void* zstd_ctx_ = nullptr;

  std::vector<McapSchema> schemas_;
  std::vector<McapChannel> channels_;
  McapChunkIndex last_chunk_;
  int index_fd_ = -1;         // the spilled Chunk Index records (see "Memory" above)
  uint64_t index_bytes_ = 0;  // bytes in it
  std::vector<uint8_t> index_out_;
  struct MetadataIndex {
    uint64_t offset;
    uint64_t length;
    std::string name;
  };
  std::vector<MetadataIndex> metadata_indexes_;
  McapStatistics stats_;

  // Open chunk.
  std::vector<uint8_t> chunk_records_;
  uint64_t chunk_start_time_ = 0;
  uint64_t chunk_end_time_ = 0;
  uint64_t chunk_messages_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_message_index_;
  std::vector<uint8_t> compressed_;
  std::vector<uint8_t> out_;
};

}  // namespace openmaster::record
