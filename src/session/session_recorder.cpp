#include "session/session_recorder.hpp"

#include <stdexcept>

namespace openmaster::session {

namespace ses = record::session;

SessionRecorder::SessionRecorder(const std::filesystem::path& path, const std::string& source_dir,
                                 const record::StringMap& metadata, bool lossless, bool practice)
    : path_(path), lossless_(lossless) {
  record::SchemaCatalogue catalogue = record::SchemaCatalogue::standard();
  catalogue.load_directory("openmaster_msgs", std::filesystem::path(source_dir) / "msg" / "msg");
  record::RecorderOptions options;
  // Lossless (simulated time): size-only chunking, identical input gives identical files. Real
  // time: the open chunk is written every 250 ms, so a killed process leaves a recording that
  // is readable up to at most 250 ms before the kill.
  options.flush_interval_ns = lossless ? 0 : 250'000'000;
  recorder_ = std::make_unique<record::Recorder>(path, std::move(catalogue), options);
  recorder_->add_metadata(ses::kSessionMetadata, metadata);
  const char* sides[] = {"right", "left"};
  for (std::size_t h = 0; h < 2; ++h) {
    auto add = [&](const ses::ChannelSpec& spec) {
      Topic t{ses::topic(sides[h], spec), std::string(spec.type), 0};
      t.id = recorder_->add_ros2_channel(t.topic, spec.type);
      topics_.push_back(t);
      return t.id;
    };
    HandChannels& c = channels_[h];
    c.master = add(ses::kMasterState);
    c.leader_js = add(ses::kLeaderJoints);
    c.leader_jf = add(ses::kLeaderTorque);
    c.wrist = add(ses::kWrist);
    c.grasp = add(ses::kGrasp);
    c.clutch = add(ses::kClutch);
    c.follower_state = add(ses::kFollowerState);
    c.tool_target = add(ses::kToolTarget);
    c.follower_js = add(ses::kFollowerJoints);
    c.timing = add(ses::kTiming);
    c.truth = add(ses::kTruth);
    if (practice) c.instrument = add(ses::kInstrument);
  }
  if (practice) {
    for (const ses::ChannelSpec* spec : {&ses::kSceneObjects, &ses::kSceneTissue}) {
      Topic t{ses::scene_topic(*spec), std::string(spec->type), 0};
      t.id = recorder_->add_ros2_channel(t.topic, spec->type);
      topics_.push_back(t);
      (spec == &ses::kSceneObjects ? scene_objects_ : scene_tissue_) = t.id;
    }
  }
  lanes_[0] = &recorder_->add_lane();
  lanes_[1] = &recorder_->add_lane();
  recorder_->start();
}

void SessionRecorder::attach_live(live::LiveServer& server) {
  for (const Topic& t : topics_) {
    const uint16_t id = server.add_ros2_channel(t.topic, t.type);
    if (id != t.id) {
      throw std::logic_error("live server channel " + t.topic + " got id " + std::to_string(id) +
                             ", the recording has " + std::to_string(t.id));
    }
  }
  live_lanes_[0] = &server.add_lane();
  live_lanes_[1] = &server.add_lane();
  // The live view's command records (accepted and refused, with the client's id), written by the
  // server thread into a lane of its own; recording only (not streamed back to the view).
  const uint16_t commands =
      recorder_->add_channel(live::kLiveCommandsTopic, "json", live::kLiveCommandRecordSchema,
                             "jsonschema", live::live_command_record_schema());
  server.set_record_sink(recorder_->add_lane(), commands);
}

SessionRecorder::~SessionRecorder() {
  try {
    (void)stop();
  } catch (...) {  // NOLINT(bugprone-empty-catch): stop() errors were reported by the caller
  }
}

record::RecorderStats SessionRecorder::stop() {
  if (!stopped_) {
    stopped_ = true;
    recorder_->stop();
  }
  return recorder_->stats();
}

}  // namespace openmaster::session
