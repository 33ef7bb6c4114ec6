// OpenMaster sessions as a LeRobot dataset (`openmaster export --lerobot OUT SESSION.mcap…`): the
// data-collection side of the console, for surgical-policy work that consumes LeRobot datasets.
//
// One episode per session, or per engagement (a run of frames in which any hand is engaged, at
// least min_engagement_s long). Frames at `fps` (default 60 Hz) on the recording's log time,
// from the first to the last MasterState of the session; each stream is resampled at the frame
// times: continuous values linearly interpolated between the samples around the frame,
// orientations by normalised linear interpolation of the quaternions (sign-aligned), flags and
// states (clutch, pedal, hold) taken from the last sample at or before the frame; before a
// stream's first sample its first value, after its last its last.
//
// Features (names per element in meta/info.json; W = console world, F = follower base):
//   observation.state  per hand: tool pose in W (m; quaternion x y z w), wrist q7 q8 (rad),
//                      grasp (0 open … 1 closed), clutch engaged, pedal pressed, the follower's
//                      measured tip in F (m) and roll (rad), the FR3's joints q1..q7 (rad)
//   action             per hand: the adapter's tip target in F (m), roll (rad), jaw (0 … 1),
//                      hold (1: the target was not valid, the follower held)
//   timestamp, frame_index, episode_index, index, task_index
// With `versius`: action[100] and observation.state[100] laid out as the CMR Versius slices of
// the Open-H datasets (docs/datasets.md), so one loader reads both.
//
// Layouts v2.1 (one Parquet file per episode, meta/*.jsonl) and v3.0 (multi-episode files,
// meta/episodes/*.parquet, meta/tasks.parquet); both with meta/info.json, meta/stats.json and
// meta/modality.json (named slices of state and action). Nothing is left half-written: the
// dataset is built in OUT.tmp.<pid> and renamed to OUT at the end; OUT must not exist.
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "dataset/parquet.hpp"

namespace openmaster::dataset {

class ExportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class EpisodeSplit { kSession, kEngagement };

struct ExportOptions {
  double fps = 60.0;
  std::string layout = "v2.1";  // "v2.1" or "v3.0"
  EpisodeSplit split = EpisodeSplit::kSession;
  double min_engagement_s = 0.5;  // kEngagement: shorter runs are not episodes
  bool versius = false;
  double translation_scaling = 1.0;  // versius: observation.state[12]
  std::string task;                  // empty: "OpenMaster <scenario>" of each session
  parquet::Codec codec = parquet::Codec::kSnappy;
  std::size_t file_rows = 1'000'000;  // v3.0: rows per data file at most
};

struct ExportReport {
  int episodes = 0;
  int64_t frames = 0;
  std::vector<std::string> hands;  // sides present
  std::vector<std::string> notes;  // what was missing, dropped or assumed
  std::size_t state_width = 0, action_width = 0;
};

ExportReport export_lerobot(const std::vector<std::filesystem::path>& sessions,
                            const std::filesystem::path& out, const ExportOptions& options);

}  // namespace openmaster::dataset
