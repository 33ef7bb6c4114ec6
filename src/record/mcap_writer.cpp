#include "record/mcap_writer.hpp"

#include <fcntl.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "record/crc32.hpp"
#include "record/mcap_io.hpp"
#include "record/schema_catalogue.hpp"

namespace openmaster::record {

using mcap_io::Out;

std::string offered_qos_profiles_yaml(const Ros2Qos& qos) {
  // Durations 0/0 = "unspecified" (the middleware default, i.e. infinite).
  auto duration = [](const char* key) {
    return std::string("  ") + key + ":\n    sec: 0\n    nsec: 0\n";
  };
  return "- history: " + std::to_string(qos.history) + "\n  depth: " + std::to_string(qos.depth) +
         "\n  reliability: " + std::to_string(qos.reliability) +
         "\n  durability: " + std::to_string(qos.durability) + "\n" + duration("deadline") +
         duration("lifespan") + "  liveliness: 1\n" + duration("liveliness_lease_duration") +
         "  avoid_ros_namespace_conventions: false\n";
}

McapWriter::~McapWriter() {
  try {
    close();
  } catch (...) {  // NOLINT(bugprone-empty-catch): destructors must not throw; close() reports
  }
  close_index_spill();
  if (zstd_ctx_ != nullptr) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zstd_ctx_));
}

void McapWriter::open_index_spill() {
  close_index_spill();
  index_bytes_ = 0;
  std::filesystem::path dir = path_.parent_path();
  if (dir.empty()) dir = ".";
  index_fd_ = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (index_fd_ < 0) {  // a file system without O_TMPFILE: a named file, unlinked at once
    std::string name = (dir / ("." + path_.filename().string() + ".chunk-index.XXXXXX")).string();
    index_fd_ = ::mkostemp(name.data(), O_CLOEXEC);
    if (index_fd_ >= 0) ::unlink(name.c_str());
  }
  if (index_fd_ < 0) {
    throw McapWriteError("mcap writer: cannot create the chunk-index spill file in " +
                         dir.string() + ": " + std::strerror(errno));
  }
}

void McapWriter::close_index_spill() noexcept {
  if (index_fd_ >= 0) ::close(index_fd_);
  index_fd_ = -1;
}

void McapWriter::open(const std::filesystem::path& path, McapWriterOptions options) {
  if (is_open()) throw McapWriteError("mcap writer: already open on " + path_.string());
  if (options.chunk_size_bytes == 0) {
    throw McapWriteError("mcap writer: chunk_size_bytes must be > 0 (got 0)");
  }
  path_ = path;
  options_ = std::move(options);
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw McapWriteError("mcap writer: cannot create " + path.string() + ": " +
                         std::strerror(errno));
  }
  offset_ = 0;
  data_crc_ = 0;
  schemas_.clear();
  channels_.clear();
  last_chunk_ = {};
  metadata_indexes_.clear();
  stats_ = {};
  chunk_records_.clear();
  chunk_records_.reserve(options_.chunk_size_bytes + 4096);
  chunk_message_index_.clear();
  chunk_messages_ = 0;
  if (options_.compression == ChunkCompression::kZstd && zstd_ctx_ == nullptr) {
    zstd_ctx_ = ZSTD_createCCtx();
    if (zstd_ctx_ == nullptr) throw McapWriteError("mcap writer: ZSTD_createCCtx failed");
  }

  open_index_spill();

  out_.clear();
  Out o(out_);
  o.bytes(kMcapMagic);
  const auto at = o.begin_record(op::kHeader);
  o.str(options_.profile);
  o.str(options_.library);
  o.end_record(at);
  write_out(out_);
}

namespace {

// Writes every byte (retrying short writes and EINTR); `what` names the file for the error.
void write_all(int fd, std::span<const uint8_t> bytes, const char* what,
               const std::filesystem::path& path, uint64_t offset) {
  const uint8_t* p = bytes.data();
  std::size_t n = bytes.size();
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw McapWriteError(std::string("mcap writer: write to ") + what + path.string() +
                           " failed at offset " + std::to_string(offset) + ": " +
                           std::strerror(errno));
    }
    p += w;
    n -= static_cast<std::size_t>(w);
    offset += static_cast<uint64_t>(w);
  }
}

}  // namespace

void McapWriter::write_out(std::span<const uint8_t> bytes) {
  data_crc_ = crc32_update(data_crc_, bytes);
  write_all(fd_, bytes, "", path_, offset_);
  offset_ += bytes.size();
}

uint16_t McapWriter::add_schema(std::string_view name, std::string_view encoding,
                                std::string_view data) {
  if (!is_open()) throw McapWriteError("mcap writer: add_schema on a closed writer");
  for (const auto& s : schemas_) {
    if (s.name == name && s.encoding == encoding && s.data == data) return s.id;
  }
  if (schemas_.size() >= 0xFFFF) throw McapWriteError("mcap writer: too many schemas");
  McapSchema s{static_cast<uint16_t>(schemas_.size() + 1), std::string(name), std::string(encoding),
               std::string(data)};
  out_.clear();
  Out o(out_);
  const auto at = o.begin_record(op::kSchema);
  o.u16(s.id);
  o.str(s.name);
  o.str(s.encoding);
  o.str(s.data);
  o.end_record(at);
  write_out(out_);
  schemas_.push_back(std::move(s));
  stats_.schema_count = static_cast<uint16_t>(schemas_.size());
  return schemas_.back().id;
}

uint16_t McapWriter::add_channel(std::string_view topic, std::string_view message_encoding,
                                 uint16_t schema_id, const StringMap& metadata) {
  if (!is_open()) throw McapWriteError("mcap writer: add_channel on a closed writer");
  if (schema_id > schemas_.size()) {
    throw McapWriteError("mcap writer: channel '" + std::string(topic) + "' refers to schema " +
                         std::to_string(schema_id) + ", but only " +
                         std::to_string(schemas_.size()) + " schemas exist");
  }
  for (const auto& c : channels_) {
    if (c.topic == topic) {
      throw McapWriteError("mcap writer: topic '" + std::string(topic) + "' already has channel " +
                           std::to_string(c.id));
    }
  }
  if (channels_.size() >= 0xFFFF) throw McapWriteError("mcap writer: too many channels");
  McapChannel c{static_cast<uint16_t>(channels_.size() + 1), schema_id, std::string(topic),
                std::string(message_encoding), metadata};
  out_.clear();
  Out o(out_);
  const auto at = o.begin_record(op::kChannel);
  o.u16(c.id);
  o.u16(c.schema_id);
  o.str(c.topic);
  o.str(c.message_encoding);
  o.string_map(c.metadata);
  o.end_record(at);
  write_out(out_);
  channels_.push_back(std::move(c));
  stats_.channel_count = static_cast<uint32_t>(channels_.size());
  return channels_.back().id;
}

uint16_t McapWriter::add_ros2_channel(std::string_view topic, std::string_view type,
                                      const SchemaCatalogue& catalogue, const Ros2Qos& qos) {
  const std::string name = SchemaCatalogue::normalise(type);
  const uint16_t schema = add_schema(name, "ros2msg", catalogue.ros2msg_schema(name));
  return add_channel(topic, "cdr", schema,
                     {{"offered_qos_profiles", offered_qos_profiles_yaml(qos)}});
}

void McapWriter::add_metadata(std::string_view name, const StringMap& metadata) {
  if (!is_open()) throw McapWriteError("mcap writer: add_metadata on a closed writer");
  out_.clear();
  Out o(out_);
  const auto at = o.begin_record(op::kMetadata);
  o.str(name);
  o.string_map(metadata);
  o.end_record(at);
  metadata_indexes_.push_back({offset_, out_.size(), std::string(name)});
  write_out(out_);
  stats_.metadata_count = static_cast<uint32_t>(metadata_indexes_.size());
}

void McapWriter::write(const McapMessage& m) {
  if (!is_open()) throw McapWriteError("mcap writer: write on a closed writer");
  if (m.channel_id == 0 || m.channel_id > channels_.size()) {
    throw McapWriteError("mcap writer: message on unknown channel " + std::to_string(m.channel_id));
  }
  if (chunk_messages_ > 0 && options_.chunk_duration_ns > 0 && m.log_time_ns >= chunk_start_time_ &&
      m.log_time_ns - chunk_start_time_ >= static_cast<uint64_t>(options_.chunk_duration_ns)) {
    write_chunk();
  }
  const uint64_t offset_in_chunk = chunk_records_.size();
  Out o(chunk_records_);
  o.u8(op::kMessage);
  o.u64(2 + 4 + 8 + 8 + m.data.size());
  o.u16(m.channel_id);
  o.u32(m.sequence);
  o.u64(m.log_time_ns);
  o.u64(m.publish_time_ns);
  o.bytes(m.data);
  chunk_message_index_[m.channel_id].emplace_back(m.log_time_ns, offset_in_chunk);
  if (chunk_messages_ == 0) {
    chunk_start_time_ = chunk_end_time_ = m.log_time_ns;
  } else {
    chunk_start_time_ = std::min(chunk_start_time_, m.log_time_ns);
    chunk_end_time_ = std::max(chunk_end_time_, m.log_time_ns);
  }
  ++chunk_messages_;
  if (stats_.message_count == 0) {
    stats_.message_start_time = stats_.message_end_time = m.log_time_ns;
  } else {
    stats_.message_start_time = std::min(stats_.message_start_time, m.log_time_ns);
    stats_.message_end_time = std::max(stats_.message_end_time, m.log_time_ns);
  }
  ++stats_.message_count;
  ++stats_.channel_message_counts[m.channel_id];
  if (chunk_records_.size() >= options_.chunk_size_bytes) write_chunk();
}

void McapWriter::write_chunk() {
  if (chunk_messages_ == 0) return;
  const uint32_t crc = crc32(chunk_records_);
  std::span<const uint8_t> payload = chunk_records_;
  std::string_view compression;
  if (options_.compression == ChunkCompression::kZstd) {
    compressed_.resize(ZSTD_compressBound(chunk_records_.size()));
    const std::size_t n = ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(zstd_ctx_), compressed_.data(),
                                            compressed_.size(), chunk_records_.data(),
                                            chunk_records_.size(), options_.zstd_level);
    if (ZSTD_isError(n) != 0U) {
      throw McapWriteError(std::string("mcap writer: zstd compression failed: ") +
                           ZSTD_getErrorName(n));
    }
    if (n < chunk_records_.size()) {  // store uncompressed when it does not shrink
      payload = std::span<const uint8_t>(compressed_.data(), n);
      compression = "zstd";
    }
  }

  McapChunkIndex idx;
  idx.message_start_time = chunk_start_time_;
  idx.message_end_time = chunk_end_time_;
  idx.chunk_start_offset = offset_;
  idx.compression = std::string(compression);
  idx.compressed_size = payload.size();
  idx.uncompressed_size = chunk_records_.size();

  out_.clear();
  Out o(out_);
  const auto at = o.begin_record(op::kChunk);
  o.u64(chunk_start_time_);
  o.u64(chunk_end_time_);
  o.u64(chunk_records_.size());
  o.u32(crc);
  o.str(compression);
  o.u64(payload.size());
  o.bytes(payload);
  o.end_record(at);
  idx.chunk_length = out_.size();
  for (const auto& [channel, entries] : chunk_message_index_) {
    idx.message_index_offsets[channel] = offset_ + out_.size();
    const auto mat = o.begin_record(op::kMessageIndex);
    o.u16(channel);
    o.u32(static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      o.u64(t);
      o.u64(off);
    }
    o.end_record(mat);
  }
  idx.message_index_length = out_.size() - idx.chunk_length;
  write_out(out_);  // chunk + its message indexes in one write
  if (options_.fsync_chunks) ::fdatasync(fd_);

  index_out_.clear();
  {
    Out io(index_out_);
    const auto iat = io.begin_record(op::kChunkIndex);
    io.u64(idx.message_start_time);
    io.u64(idx.message_end_time);
    io.u64(idx.chunk_start_offset);
    io.u64(idx.chunk_length);
    io.u16_u64_map(idx.message_index_offsets);
    io.u64(idx.message_index_length);
    io.str(idx.compression);
    io.u64(idx.compressed_size);
    io.u64(idx.uncompressed_size);
    io.end_record(iat);
  }
  write_all(index_fd_, index_out_, "the chunk-index spill file of ", path_, index_bytes_);
  index_bytes_ += index_out_.size();
  last_chunk_ = std::move(idx);
  ++stats_.chunk_count;
  chunk_records_.clear();
  chunk_message_index_.clear();
  chunk_messages_ = 0;
}

void McapWriter::flush() {
  if (!is_open()) return;
  write_chunk();
}

void McapWriter::close() {
  if (!is_open()) return;
  struct FdCloser {
    int& fd;
    ~FdCloser() {
      if (fd >= 0) ::close(fd);
      fd = -1;
    }
  } closer{fd_};

  write_chunk();
  out_.clear();
  {
    Out o(out_);
    const auto at = o.begin_record(op::kDataEnd);
    o.u32(data_crc_);
    o.end_record(at);
  }
  write_out(out_);

  // The summary is written in three pieces (the records held in memory, the Chunk Index records
  // copied from the spill file, then the rest); its CRC runs over all of them.
  const uint64_t summary_start = offset_;
  uint32_t summary_crc = 0;
  std::vector<uint8_t> s;
  auto emit = [&](std::span<const uint8_t> bytes) {
    summary_crc = crc32_update(summary_crc, bytes);
    write_out(bytes);
  };
  struct Group {
    uint8_t opcode;
    uint64_t start;
    uint64_t length;
  };
  std::vector<Group> groups;
  Out o(s);
  uint64_t s_start = summary_start;                // file offset of s[0]
  auto group = [&](uint8_t opcode, auto&& body) {  // a group of records built in `s`
    const std::size_t before = s.size();
    body();
    if (s.size() > before) groups.push_back({opcode, s_start + before, s.size() - before});
  };
  group(op::kSchema, [&] {
    for (const auto& sc : schemas_) {
      const auto at = o.begin_record(op::kSchema);
      o.u16(sc.id);
      o.str(sc.name);
      o.str(sc.encoding);
      o.str(sc.data);
      o.end_record(at);
    }
  });
  group(op::kChannel, [&] {
    for (const auto& c : channels_) {
      const auto at = o.begin_record(op::kChannel);
      o.u16(c.id);
      o.u16(c.schema_id);
      o.str(c.topic);
      o.str(c.message_encoding);
      o.string_map(c.metadata);
      o.end_record(at);
    }
  });
  group(op::kStatistics, [&] {
    const auto at = o.begin_record(op::kStatistics);
    o.u64(stats_.message_count);
    o.u16(stats_.schema_count);
    o.u32(stats_.channel_count);
    o.u32(stats_.attachment_count);
    o.u32(stats_.metadata_count);
    o.u32(stats_.chunk_count);
    o.u64(stats_.message_start_time);
    o.u64(stats_.message_end_time);
    o.u16_u64_map(stats_.channel_message_counts);
    o.end_record(at);
  });
  emit(s);

  // Chunk Indexes, straight from the spill file.
  if (index_bytes_ > 0) {
    groups.push_back({op::kChunkIndex, offset_, index_bytes_});
    if (::lseek(index_fd_, 0, SEEK_SET) != 0) {
      throw McapWriteError("mcap writer: cannot rewind the chunk-index spill file of " +
                           path_.string() + ": " + std::strerror(errno));
    }
    std::vector<uint8_t> block(std::size_t{1} << 16);
    uint64_t left = index_bytes_;
    while (left > 0) {
      const ssize_t n = ::read(index_fd_, block.data(), std::min<uint64_t>(left, block.size()));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        throw McapWriteError("mcap writer: cannot read back the chunk-index spill file of " +
                             path_.string() + " (" + std::to_string(left) + " bytes missing)" +
                             (n < 0 ? std::string(": ") + std::strerror(errno) : std::string()));
      }
      emit(std::span<const uint8_t>(block.data(), static_cast<std::size_t>(n)));
      left -= static_cast<uint64_t>(n);
    }
  }
  close_index_spill();

  s.clear();
  s_start = offset_;
  group(op::kMetadataIndex, [&] {
    for (const auto& m : metadata_indexes_) {
      const auto at = o.begin_record(op::kMetadataIndex);
      o.u64(m.offset);
      o.u64(m.length);
      o.str(m.name);
      o.end_record(at);
    }
  });
  const uint64_t summary_offset_start = s_start + s.size();
  for (const auto& g : groups) {
    const auto at = o.begin_record(op::kSummaryOffset);
    o.u8(g.opcode);
    o.u64(g.start);
    o.u64(g.length);
    o.end_record(at);
  }
  // Footer: the summary CRC covers the summary, the summary offsets and the footer's own fields
  // up to (not including) the CRC.
  o.u8(op::kFooter);
  o.u64(20);
  o.u64(summary_start);
  o.u64(summary_offset_start);
  summary_crc = crc32_update(summary_crc, s);
  o.u32(summary_crc);
  o.bytes(kMcapMagic);
  write_out(s);
  if (::fsync(fd_) != 0 && errno != EINVAL) {
    throw McapWriteError("mcap writer: fsync of " + path_.string() +
                         " failed: " + std::strerror(errno));
  }
}

}  // namespace openmaster::record
