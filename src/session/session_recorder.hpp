#pragma once
// The session recording of the `sim`, `console` and `follower` commands: every channel of
// record/session_layout.hpp for each hand, written by the record part's Recorder thread. Producers
// push through lock-free lanes. In lossless mode (headless simulation, where simulated time simply
// waits) a producer that finds its lane full yields until the writer has made room, so nothing is
// lost; in real-time mode a full lane drops the message and counts it.

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "live/live_server.hpp"
#include "record/recorder.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_layout.hpp"
#include "record/session_msgs.hpp"

namespace openmaster::session {

struct HandChannels {
  uint16_t master = 0, leader_js = 0, leader_jf = 0, wrist = 0, grasp = 0, clutch = 0,
           follower_state = 0, tool_target = 0, follower_js = 0, timing = 0, truth = 0;
  uint16_t instrument = 0;  // practice scene only (0: not registered)
};

class SessionRecorder {
 public:
  // Opens `path` and registers every channel for both hands ("right", "left"); with `practice`,
  // the practice scene's channels too (record/session_layout.hpp).
  SessionRecorder(const std::filesystem::path& path, const std::string& source_dir,
                  const record::StringMap& metadata, bool lossless, bool practice = false);
  ~SessionRecorder();

  [[nodiscard]] const HandChannels& channels(int hand) const {
    return channels_[static_cast<std::size_t>(hand)];
  }
  // The practice scene's channels (0 unless constructed with practice).
  [[nodiscard]] uint16_t scene_objects() const { return scene_objects_; }
  [[nodiscard]] uint16_t scene_tissue() const { return scene_tissue_; }
  // One lane per producer thread.
  record::RecordLane& lane(int index) { return *lanes_[static_cast<std::size_t>(index)]; }

  // Streams every pushed message to a live server as well (the `--ui` view): registers the same
  // channels there (same ids; throws std::logic_error if the server already has other channels)
  // and one live lane per recorder lane. Call before the producers start; the server must
  // outlive the producers. A full live lane drops the message (counted by the server); the
  // recording is unaffected. Also adds the recording channel /openmaster/live/commands (JSON) and
  // gives the server a lane of its own for its command records.
  void attach_live(live::LiveServer& server);

  template <typename Msg>
  void push(record::RecordLane& lane, uint16_t channel, uint32_t seq, int64_t log_ns,
            int64_t publish_ns, const Msg& msg) noexcept {
    if (lossless_) {
      while (lane.queued() >= record::RecordLane::Ring::capacity()) std::this_thread::yield();
    }
    (void)lane.push_message(channel, seq, log_ns, publish_ns, msg);
    if (live_lanes_[0] != nullptr) {
      record::RecordLane* live = &lane == lanes_[0] ? live_lanes_[0] : live_lanes_[1];
      (void)live->push_message(channel, seq, log_ns, publish_ns, msg);
    }
  }

  // Drains every lane, writes the summary and closes the file.
  record::RecorderStats stop();
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  bool lossless_;
  std::unique_ptr<record::Recorder> recorder_;
  std::array<HandChannels, 2> channels_{};
  uint16_t scene_objects_ = 0, scene_tissue_ = 0;
  std::array<record::RecordLane*, 2> lanes_{};
  std::array<record::RecordLane*, 2> live_lanes_{};
  struct Topic {
    std::string topic, type;
    uint16_t id = 0;
  };
  std::vector<Topic> topics_;  // in registration order
  bool stopped_ = false;
};

}  // namespace openmaster::session
