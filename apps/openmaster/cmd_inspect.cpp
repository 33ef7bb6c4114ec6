// `openmaster inspect FILE.mcap`: what a recording holds — profile, schemas, channels with message
// counts and a CRC-32 digest of each channel's payloads (two recordings with equal digests carry
// bit-identical messages), and whether the file is complete.

#include <fmt/core.h>

#include <map>

#include "openmaster/command.hpp"
#include "record/crc32.hpp"
#include "record/mcap_reader.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_inspect {
namespace {

using namespace openmaster;

int run(const std::string& path) {
  record::McapReader reader;
  const record::McapStatus st = reader.open(path);
  if (!st.ok() &&
      (st.error == record::McapError::kIoError || st.error == record::McapError::kNotMcap)) {
    fmt::print(stderr, "openmaster inspect: {}: {}\n", path, st.message);
    return 2;
  }
  struct Tally {
    uint64_t count = 0;
    uint32_t crc = 0;
  };
  std::map<uint16_t, Tally> tally;
  const record::McapScanReport report = reader.read_messages([&](const record::McapMessageView& m) {
    Tally& t = tally[m.channel_id];
    ++t.count;
    t.crc = record::crc32_update(t.crc, m.data);
  });
  fmt::print("file     {}\nprofile  {}  library {}  summary {}\n", path, reader.profile(),
             reader.library(), reader.has_summary() ? "yes" : "no");
  for (const auto& m : reader.metadata()) {
    fmt::print("metadata {}:", m.name);
    for (const auto& [k, v] : m.metadata) fmt::print(" {}={}", k, v);
    fmt::print("\n");
  }
  fmt::print("{:>4}  {:<40} {:<34} {:>9}  {}\n", "id", "topic", "schema", "messages", "digest");
  for (const auto& [id, ch] : reader.channels()) {
    const record::McapSchema* schema = reader.schema_of(id);
    const Tally t = tally.count(id) ? tally.at(id) : Tally{};
    fmt::print("{:>4}  {:<40} {:<34} {:>9}  {:08x}\n", id, ch.topic, schema ? schema->name : "-",
               t.count, t.crc);
  }
  fmt::print("messages {}  chunks {}  bad chunks {}  complete {}\n", report.messages, report.chunks,
             report.bad_chunks, report.status.ok() && report.reached_data_end ? "yes" : "no");
  if (!report.status.ok()) fmt::print("problem  {}\n", report.status.message);
  return report.status.ok() ? 0 : 1;
}

const openmaster::cli::Registration kRegistration{
    "inspect", "List a recording's schemas, channels, message counts and payload digests",
    [](CLI::App& sub) {
      auto path = std::make_shared<std::string>();
      sub.add_option("file", *path, "recording (.mcap)")->required();
      sub.callback([path] {
        const int code = run(*path);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_inspect
