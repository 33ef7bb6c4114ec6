#pragma once
// Shared by the MCAP tests: a deterministic multi-channel session written with McapWriter, and
// what was written (to compare the read-back against).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "record/mcap_writer.hpp"
#include "record/schema_catalogue.hpp"

namespace openmaster::record::test {

struct WrittenMessage {
  uint16_t channel_id;
  uint32_t sequence;
  uint64_t log_time_ns;
  uint64_t publish_time_ns;
  std::vector<uint8_t> data;
};

struct WrittenSession {
  std::filesystem::path path;
  std::vector<WrittenMessage> messages;
  std::vector<std::string> topics;  // index = channel id − 1
  McapStatistics statistics;
  std::vector<McapChunkIndex> chunks;
};

// A unique path under the system temp folder (removed by the caller).
std::filesystem::path temp_path(const std::string& stem);

// `seconds` of a 200 Hz session over 8 channels (PoseStamped, JointState, Joy, MasterState, …),
// with the given writer options (small chunks by default so there are many).
WrittenSession write_session(const std::filesystem::path& path, double seconds,
                             McapWriterOptions options);

// Catalogue with the standard types and openmaster_msgs/MasterState.
SchemaCatalogue test_catalogue();

}  // namespace openmaster::record::test
