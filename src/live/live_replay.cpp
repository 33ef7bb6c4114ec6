#include "live/live_replay.hpp"

#include <chrono>
#include <stdexcept>
#include <thread>

namespace openmaster::live {

using record::McapMessageView;
using record::McapReader;
using record::McapScanReport;
using record::McapSchema;
using record::McapStatistics;

std::map<uint16_t, uint16_t> advertise_recording(const McapReader& reader, LiveServer& server) {
  std::map<uint16_t, uint16_t> map;
  for (const auto& [id, channel] : reader.channels()) {
    const McapSchema* schema = reader.schema_of(id);
    const std::string_view data = schema != nullptr ? std::string_view(schema->data) : "";
    map[id] = server.add_channel(channel.topic, channel.message_encoding,
                                 schema != nullptr ? schema->name : std::string(),
                                 schema != nullptr ? schema->encoding : std::string(), data);
  }
  return map;
}

LiveReplayReport replay_recording(const McapReader& reader, LiveServer& server,
                                  const std::map<uint16_t, uint16_t>& channel_map,
                                  const LiveReplayOptions& options, const std::atomic<bool>& stop) {
  if (!(options.speed > 0.0)) {
    throw std::invalid_argument("replay: speed must be > 0, got " + std::to_string(options.speed));
  }
  using Clock = std::chrono::steady_clock;
  LiveReplayReport report;
  const McapStatistics& st = reader.statistics();
  const uint64_t first = st.message_start_time;
  report.span_ns = st.message_end_time >= first ? st.message_end_time - first : 0;
  // One sample period of the busiest channel: the gap left between passes when looping, so a
  // looped periodic recording stays periodic.
  uint64_t busiest = 0;
  for (const auto& [id, count] : st.channel_message_counts) busiest = std::max(busiest, count);
  const uint64_t period =
      busiest > 1 ? std::max<uint64_t>(report.span_ns / (busiest - 1), 1) : 1'000'000;
  const auto start = Clock::now();
  uint64_t pass_offset = 0;
  int64_t skipped_ns = 0;  // wall time given up after falling behind by more than max_lag_ns
  while (!stop.load()) {
    const McapScanReport scan = reader.read_messages([&](const McapMessageView& m) {
      if (stop.load()) return;
      const auto it = channel_map.find(m.channel_id);
      if (it == channel_map.end()) return;
      const uint64_t rel = m.log_time_ns - first + pass_offset;
      const auto due =
          start + std::chrono::nanoseconds(
                      static_cast<int64_t>(static_cast<double>(rel) / options.speed) + skipped_ns);
      auto now = Clock::now();
      if (now - due > std::chrono::nanoseconds(options.max_lag_ns)) {
        skipped_ns += std::chrono::duration_cast<std::chrono::nanoseconds>(now - due).count();
      }
      while (now < due && !stop.load()) {
        std::this_thread::sleep_for(
            std::min<Clock::duration>(due - now, std::chrono::milliseconds(20)));
        now = Clock::now();
      }
      const auto log_time = static_cast<int64_t>(m.log_time_ns + pass_offset);
      // Not a control loop: when the ring is full, give the server thread a moment.
      bool ok = server.publish(it->second, log_time, m.data);
      for (int retry = 0; !ok && retry < 50 && m.data.size() <= record::kRecordSlotPayload;
           ++retry) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        ok = server.publish(it->second, log_time, m.data);
      }
      ok ? ++report.messages : ++report.dropped;
    });
    if (!scan.status.ok() && report.status.ok()) report.status = scan.status;
    if (stop.load()) break;
    ++report.passes;
    if (!options.loop) break;
    pass_offset += report.span_ns + period;
  }
  return report;
}

}  // namespace openmaster::live
