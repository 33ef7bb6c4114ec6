// `openmaster export --lerobot OUT SESSION.mcap…`: sessions as a LeRobot dataset (v2.1 or v3.0),
// for robot-learning work that reads LeRobot datasets (dataset/lerobot_export.hpp).

#include <fmt/core.h>
#include <fmt/ranges.h>

#include <filesystem>
#include <string>
#include <vector>

#include "dataset/lerobot_export.hpp"
#include "openmaster/command.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_export {
namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  std::string lerobot;
  std::vector<std::string> sessions;
  dataset::ExportOptions options;
  std::string episodes = "session";
  std::string codec = "snappy";
};

int run(ExportArgs& a) {
  if (a.episodes == "session") {
    a.options.split = dataset::EpisodeSplit::kSession;
  } else if (a.episodes == "engagement") {
    a.options.split = dataset::EpisodeSplit::kEngagement;
  } else {
    fmt::print(stderr, "openmaster export: --episodes '{}' (session or engagement)\n", a.episodes);
    return 2;
  }
  if (a.codec == "snappy") {
    a.options.codec = dataset::parquet::Codec::kSnappy;
  } else if (a.codec == "zstd") {
    a.options.codec = dataset::parquet::Codec::kZstd;
  } else if (a.codec == "none") {
    a.options.codec = dataset::parquet::Codec::kUncompressed;
  } else {
    fmt::print(stderr, "openmaster export: --codec '{}' (snappy, zstd or none)\n", a.codec);
    return 2;
  }
  std::vector<fs::path> sessions(a.sessions.begin(), a.sessions.end());
  try {
    const dataset::ExportReport r = dataset::export_lerobot(sessions, a.lerobot, a.options);
    for (const std::string& n : r.notes) fmt::print(stderr, "openmaster export: note: {}\n", n);
    fmt::print(
        "wrote {} (LeRobot {}): {} episode(s), {} frames at {} Hz, hands {}, "
        "observation.state[{}], action[{}]\n",
        a.lerobot, a.options.layout, r.episodes, r.frames, a.options.fps, fmt::join(r.hands, "+"),
        r.state_width, r.action_width);
  } catch (const dataset::ExportError& e) {
    fmt::print(stderr, "openmaster {}\n", e.what());
    return 2;
  } catch (const dataset::parquet::Error& e) {
    fmt::print(stderr, "openmaster export: {}\n", e.what());
    return 1;
  }
  return 0;
}

const openmaster::cli::Registration kRegistration{
    "export", "Export session recordings as a LeRobot dataset (Parquet, v2.1 or v3.0)",
    [](CLI::App& sub) {
      auto args = std::make_shared<ExportArgs>();
      sub.add_option("--lerobot", args->lerobot, "the dataset directory to write (must not exist)")
          ->required();
      sub.add_option("sessions", args->sessions, "session recordings (.mcap)")->required();
      sub.add_option("--fps", args->options.fps, "frame rate, Hz")->capture_default_str();
      sub.add_option("--layout", args->options.layout, "LeRobot layout: v2.1 or v3.0")
          ->capture_default_str();
      sub.add_option("--episodes", args->episodes, "one episode per 'session' or per 'engagement'")
          ->capture_default_str();
      sub.add_option("--min-engagement", args->options.min_engagement_s,
                     "--episodes engagement: shortest engagement exported, s")
          ->capture_default_str();
      sub.add_flag("--versius", args->options.versius,
                   "action[100] and observation.state[100] as the CMR Versius slices (Open-H)");
      sub.add_option("--translation-scaling", args->options.translation_scaling,
                     "--versius: observation.state[12], the hand-to-instrument scaling")
          ->capture_default_str();
      sub.add_option("--task", args->options.task,
                     "the task text of every episode (default: from each session's scenario)");
      sub.add_option("--codec", args->codec, "Parquet codec: snappy, zstd or none")
          ->capture_default_str();
      sub.callback([args] {
        const int code = run(*args);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_export
