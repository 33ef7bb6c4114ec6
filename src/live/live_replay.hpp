#pragma once
// Replays a recording into a LiveServer with its original timing: every channel of the file is
// advertised with the file's own schema (name, encoding, text) and message encoding, and each
// message is published at start + (log_time − first log_time) / speed on the wall clock, with
// its CDR bytes unchanged. With loop, the file repeats and log times keep increasing (each pass
// is shifted by the recording's span plus one sample period of its busiest channel).

#include <atomic>
#include <cstdint>
#include <map>
#include <string>

#include "live/live_server.hpp"
#include "record/mcap_reader.hpp"

namespace openmaster::live {

struct LiveReplayOptions {
  double speed = 1.0;                // playback rate, × real time (> 0)
  bool loop = false;                 // repeat until stopped
  int64_t max_lag_ns = 200'000'000;  // if the thread falls this far behind, skip ahead, ns

  template <class V>
  void visit(V& v) {
    v("speed", speed);
    v("loop", loop);
    v("max_lag_ns", max_lag_ns);
  }
};

struct LiveReplayReport {
  uint64_t messages = 0;      // published into the server
  uint64_t dropped = 0;       // refused by the ring (full or larger than a slot)
  uint64_t passes = 0;        // complete passes through the file
  uint64_t span_ns = 0;       // last − first log time of the file
  record::McapStatus status;  // first problem reading the file (ok if none)
};

// Adds the reader's channels to `server` (returns file channel id → server channel id).
std::map<uint16_t, uint16_t> advertise_recording(const record::McapReader& reader,
                                                 LiveServer& server);

// Publishes the recording through `server.publish()` (so: call from one thread) until the end
// (or forever with loop) or until `stop` becomes true. Throws std::invalid_argument on speed ≤ 0.
LiveReplayReport replay_recording(const record::McapReader& reader, LiveServer& server,
                                  const std::map<uint16_t, uint16_t>& channel_map,
                                  const LiveReplayOptions& options, const std::atomic<bool>& stop);

}  // namespace openmaster::live
