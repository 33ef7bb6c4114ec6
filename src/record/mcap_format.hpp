#pragma once
// MCAP file format constants and the summary records shared by the writer and the reader
// (reference/ecosystem.md §4.1–4.2). All integers little-endian; times are ns (log_time and
// publish_time as the writer gave them).

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace openmaster::record {

inline constexpr std::array<uint8_t, 8> kMcapMagic = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
inline constexpr std::size_t kRecordPrefixSize = 9;  // opcode u8 + content length u64
inline constexpr std::size_t kFooterRecordSize = kRecordPrefixSize + 20;
inline constexpr std::size_t kDataEndRecordSize = kRecordPrefixSize + 4;

namespace op {
inline constexpr uint8_t kHeader = 0x01;
inline constexpr uint8_t kFooter = 0x02;
inline constexpr uint8_t kSchema = 0x03;
inline constexpr uint8_t kChannel = 0x04;
inline constexpr uint8_t kMessage = 0x05;
inline constexpr uint8_t kChunk = 0x06;
inline constexpr uint8_t kMessageIndex = 0x07;
inline constexpr uint8_t kChunkIndex = 0x08;
inline constexpr uint8_t kAttachment = 0x09;
inline constexpr uint8_t kAttachmentIndex = 0x0A;
inline constexpr uint8_t kStatistics = 0x0B;
inline constexpr uint8_t kMetadata = 0x0C;
inline constexpr uint8_t kMetadataIndex = 0x0D;
inline constexpr uint8_t kSummaryOffset = 0x0E;
inline constexpr uint8_t kDataEnd = 0x0F;
}  // namespace op

using StringMap = std::map<std::string, std::string>;

struct McapSchema {
  uint16_t id = 0;
  std::string name;      // e.g. "sensor_msgs/msg/JointState"
  std::string encoding;  // e.g. "ros2msg"
  std::string data;      // e.g. the ros2msg definition text
  bool operator==(const McapSchema&) const = default;
};

struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  // e.g. "cdr"
  StringMap metadata;
  bool operator==(const McapChannel&) const = default;
};

struct McapChunkIndex {
  uint64_t message_start_time = 0;
  uint64_t message_end_time = 0;
  uint64_t chunk_start_offset = 0;                     // file offset of the Chunk record's opcode
  uint64_t chunk_length = 0;                           // whole record, opcode and length included
  std::map<uint16_t, uint64_t> message_index_offsets;  // channel → file offset of its index
  uint64_t message_index_length = 0;                   // all Message Index records of the chunk
  std::string compression;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
  bool operator==(const McapChunkIndex&) const = default;
};

struct McapStatistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t attachment_count = 0;
  uint32_t metadata_count = 0;
  uint32_t chunk_count = 0;
  uint64_t message_start_time = 0;
  uint64_t message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
  bool operator==(const McapStatistics&) const = default;
};

struct McapMetadata {
  std::string name;
  StringMap metadata;
  bool operator==(const McapMetadata&) const = default;
};

}  // namespace openmaster::record
