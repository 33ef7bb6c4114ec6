// The independent reader: @mcap/core (npm, tests/record/js) reads a recording written by our
// writer — every schema, channel and message, CRCs checked — and must find exactly what was
// written: first a synthetic session of known messages, then a real session file written by
// `openmaster sim`, whose per-channel counts must equal what the simulation published (its
// summary.json). node_modules is installed on first use (`npm ci`, offline cache first).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "mcap_fixture.hpp"
#include "record/crc32.hpp"
#include "record/mcap_reader.hpp"
#include "record/session_layout.hpp"
#include "support/test_tools.hpp"

namespace openmaster::record {
namespace {

const std::filesystem::path kJsDir = test_tools::js_dir("tests/record/js");

std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

using CommandResult = test_tools::ShellResult;

CommandResult run(const std::string& command) { return test_tools::shell(command); }

// "" when node and the npm packages of tests/record/js are ready (installed on first use), else
// the failure naming what is missing (support/test_tools.hpp): never a skip.
std::string prepare_node() {
  if (std::string why = test_tools::need_node(); !why.empty()) return why;
  return test_tools::need_npm_packages(kJsDir, {"@mcap/core", "fzstd"});
}

struct Expected {
  std::map<uint16_t, uint64_t> counts;
  std::map<uint16_t, uint32_t> crcs;
};

std::string expected_json(const McapReader& summary_source, const Expected& e, bool truncated,
                          uint64_t chunk_count) {
  std::ostringstream o;
  o << "{\"profile\":\"ros2\",\"truncated\":" << (truncated ? "true" : "false")
    << ",\"chunk_count\":" << chunk_count << ",\"schemas\":[";
  bool first = true;
  for (const auto& [id, s] : summary_source.schemas()) {
    o << (first ? "" : ",") << "{\"id\":" << id << ",\"name\":" << json_string(s.name)
      << ",\"encoding\":" << json_string(s.encoding) << ",\"data\":" << json_string(s.data) << "}";
    first = false;
  }
  o << "],\"channels\":[";
  first = true;
  for (const auto& [id, c] : summary_source.channels()) {
    o << (first ? "" : ",") << "{\"id\":" << id << ",\"topic\":" << json_string(c.topic)
      << ",\"schema_id\":" << c.schema_id
      << ",\"message_encoding\":" << json_string(c.message_encoding)
      << ",\"metadata_keys\":[\"offered_qos_profiles\"]}";
    first = false;
  }
  uint64_t total = 0;
  o << "],\"channel_counts\":{";
  first = true;
  for (const auto& [id, n] : e.counts) {
    o << (first ? "" : ",") << "\"" << id << "\":" << n;
    total += n;
    first = false;
  }
  o << "},\"channel_crcs\":{";
  first = true;
  for (const auto& [id, c] : e.crcs) {
    o << (first ? "" : ",") << "\"" << id << "\":" << c;
    first = false;
  }
  o << "},\"message_count\":" << total << "}";
  return o.str();
}

// Per channel: count and CRC of the concatenated payloads of the messages `keep` accepts.
template <typename Keep>
Expected tally(const test::WrittenSession& s, Keep keep) {
  Expected e;
  for (uint16_t id = 1; id <= s.topics.size(); ++id) {
    e.counts[id] = 0;
    e.crcs[id] = 0;
  }
  for (std::size_t i = 0; i < s.messages.size(); ++i) {
    if (!keep(i)) continue;
    const auto& m = s.messages[i];
    ++e.counts[m.channel_id];
    e.crcs[m.channel_id] = crc32_update(e.crcs[m.channel_id], m.data);
  }
  return e;
}

class McapCoreReader : public ::testing::Test {
 protected:
  void SetUp() override { OPENMASTER_REQUIRE_TOOL(prepare_node()); }
  CommandResult node(const std::filesystem::path& mcap, const std::string& expected) {
    const auto exp_path = test::temp_path("expected").replace_extension(".json");
    std::ofstream(exp_path) << expected;
    CommandResult r = run("cd '" + kJsDir.string() + "' && node read_mcap.mjs '" + mcap.string() +
                          "' '" + exp_path.string() + "'");
    std::filesystem::remove(exp_path);
    return r;
  }
};

TEST_F(McapCoreReader, ReadsEverySchemaChannelAndMessageWithValidCrcs) {
  McapWriterOptions o;
  o.chunk_size_bytes = 32 * 1024;
  const auto s = test::write_session(test::temp_path("js"), 5.0, o);
  ASSERT_GT(s.chunks.size(), 5U);
  McapReader r;
  ASSERT_TRUE(r.open(s.path).ok());
  const auto e = tally(s, [](std::size_t) { return true; });
  const CommandResult out = node(s.path, expected_json(r, e, false, s.chunks.size()));
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_NE(out.output.find("\"ok\":true"), std::string::npos) << out.output;
  EXPECT_NE(out.output.find("\"indexed_messages\":" + std::to_string(s.messages.size())),
            std::string::npos)
      << out.output;

  // The check can fail: one payload byte changed in the expectation is caught.
  auto wrong = e;
  wrong.crcs[3] ^= 1U;
  const CommandResult bad = node(s.path, expected_json(r, wrong, false, s.chunks.size()));
  EXPECT_EQ(bad.exit_code, 1) << bad.output;
  EXPECT_NE(bad.output.find("channel 3: payload CRC"), std::string::npos) << bad.output;
  std::filesystem::remove(s.path);
}

TEST_F(McapCoreReader, TruncatedFileYieldsTheCompleteChunks) {
  McapWriterOptions o;
  o.chunk_size_bytes = 16 * 1024;
  const auto s = test::write_session(test::temp_path("js_trunc"), 5.0, o);
  ASSERT_GT(s.chunks.size(), 6U);
  McapReader full;
  ASSERT_TRUE(full.open(s.path).ok());
  std::vector<uint64_t> chunk_of;
  (void)full.read_messages([&](const McapMessageView& m) { chunk_of.push_back(m.chunk_offset); });
  ASSERT_EQ(chunk_of.size(), s.messages.size());
  const auto& cut_chunk = s.chunks[s.chunks.size() / 2];
  const uint64_t cut = cut_chunk.chunk_start_offset + cut_chunk.chunk_length / 3;

  std::ifstream in(s.path, std::ios::binary);
  std::vector<char> bytes(cut);
  in.read(bytes.data(), static_cast<std::streamsize>(cut));
  const auto cut_path = test::temp_path("js_cut");
  std::ofstream(cut_path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(cut));

  const auto e =
      tally(s, [&](std::size_t i) { return chunk_of[i] < cut_chunk.chunk_start_offset; });
  const CommandResult out = node(cut_path, expected_json(full, e, true, 0));
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_NE(out.output.find("\"ok\":true"), std::string::npos) << out.output;
  std::filesystem::remove(s.path);
  std::filesystem::remove(cut_path);
}

// A session file from `openmaster sim` (short clutch scenario, both hands): our reader's
// per-channel counts equal what the session published, and @mcap/core reads back the same schemas,
// channels, counts and payload CRCs — from the complete file and from a copy cut in the middle of a
// chunk.
TEST_F(McapCoreReader, ReadsARealSimSessionFileAndItsTruncatedCopy) {
  const auto dir = std::filesystem::temp_directory_path() / "openmaster_js_sim_session";
  std::filesystem::remove_all(dir);
  const CommandResult sim =
      run(std::string(OPENMASTER_EXE) + " sim --scenario clutch --duration 4 --seed 5 --out '" +
          dir.string() + "'");
  ASSERT_EQ(sim.exit_code, 0) << sim.output;
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "summary.json"));
  const auto path = dir / "session.mcap";

  McapReader ours;
  ASSERT_TRUE(ours.open(path).ok());
  Expected e;
  for (const auto& [id, c] : ours.channels()) {
    e.counts[id] = 0;
    e.crcs[id] = 0;
  }
  std::vector<uint64_t> chunk_of;
  std::vector<uint16_t> channel_of;
  std::vector<std::vector<uint8_t>> payloads;
  const McapScanReport rep = ours.read_messages([&](const McapMessageView& m) {
    ++e.counts[m.channel_id];
    e.crcs[m.channel_id] = crc32_update(e.crcs[m.channel_id], m.data);
    chunk_of.push_back(m.chunk_offset);
    channel_of.push_back(m.channel_id);
    payloads.emplace_back(m.data.begin(), m.data.end());
  });
  ASSERT_TRUE(rep.status.ok()) << rep.status.message;

  // What was published: every recorded message written, none dropped; per hand the console
  // writes its seven channels once per 200-Hz cycle (one master state published on the link per
  // cycle) and the follower one timing record and one tool target per delivered master state.
  EXPECT_EQ(summary["recording"]["dropped"].get<uint64_t>(), 0U);
  EXPECT_EQ(rep.messages, summary["recording"]["messages"].get<uint64_t>());
  std::map<std::string, uint64_t> by_topic;
  std::set<std::string> schemas_used;
  for (const auto& [id, c] : ours.channels()) {
    by_topic[c.topic] = e.counts[id];
    ASSERT_NE(ours.schema_of(id), nullptr) << c.topic;
    schemas_used.insert(ours.schema_of(id)->name);
    EXPECT_GT(e.counts[id], 0U) << c.topic;
  }
  EXPECT_EQ(ours.channels().size(), 2 * session::kAllChannels.size());
  EXPECT_EQ(ours.schemas().size(), schemas_used.size());
  uint64_t master = 0, timing = 0;
  for (const char* side : {"right", "left"}) {
    const uint64_t n = by_topic[session::topic(side, session::kMasterState)];
    master += n;
    timing += by_topic[session::topic(side, session::kTiming)];
    EXPECT_EQ(n, 4U * 200U) << side;  // 4 s at 200 Hz
    for (const auto& spec : {session::kLeaderJoints, session::kLeaderTorque, session::kWrist,
                             session::kGrasp, session::kClutch, session::kTruth}) {
      EXPECT_EQ(by_topic[session::topic(side, spec)], n) << side << " " << spec.suffix;
    }
    EXPECT_EQ(by_topic[session::topic(side, session::kToolTarget)],
              by_topic[session::topic(side, session::kTiming)])
        << side;
  }
  EXPECT_EQ(master, summary["link"]["published"].get<uint64_t>());
  EXPECT_EQ(timing, summary["link"]["delivered"].get<uint64_t>());

  std::vector<uint64_t> chunks(chunk_of.begin(), chunk_of.end());
  std::sort(chunks.begin(), chunks.end());
  chunks.erase(std::unique(chunks.begin(), chunks.end()), chunks.end());
  ASSERT_GE(chunks.size(), 3U);
  ASSERT_NE(chunks.front(), 0U) << "messages outside chunks";
  const CommandResult out = node(path, expected_json(ours, e, false, chunks.size()));
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_NE(out.output.find("\"indexed_messages\":" + std::to_string(rep.messages)),
            std::string::npos)
      << out.output;

  // Cut a third of the way into a chunk in the middle: both readers yield exactly the messages
  // of the chunks before it.
  const std::size_t k = chunks.size() / 2;
  const uint64_t cut = chunks[k] + (chunks[k + 1] - chunks[k]) / 3;
  Expected kept;
  for (const auto& [id, n] : e.counts) {
    kept.counts[id] = 0;
    kept.crcs[id] = 0;
  }
  for (std::size_t i = 0; i < chunk_of.size(); ++i) {
    if (chunk_of[i] >= chunks[k]) continue;
    ++kept.counts[channel_of[i]];
    kept.crcs[channel_of[i]] = crc32_update(kept.crcs[channel_of[i]], payloads[i]);
  }
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes(cut);
  in.read(bytes.data(), static_cast<std::streamsize>(cut));
  const auto cut_path = dir / "session_cut.mcap";
  std::ofstream(cut_path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(cut));
  McapReader partial;
  (void)partial.open(cut_path);
  uint64_t partial_messages = 0;
  (void)partial.read_messages([&](const McapMessageView&) { ++partial_messages; });
  uint64_t expected_kept = 0;
  for (const auto& [id, n] : kept.counts) expected_kept += n;
  EXPECT_GT(expected_kept, 0U);
  EXPECT_EQ(partial_messages, expected_kept);
  const CommandResult cut_out = node(cut_path, expected_json(ours, kept, true, 0));
  EXPECT_EQ(cut_out.exit_code, 0) << cut_out.output;
  EXPECT_NE(cut_out.output.find("\"stream_messages\":" + std::to_string(expected_kept)),
            std::string::npos)
      << cut_out.output;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace openmaster::record
