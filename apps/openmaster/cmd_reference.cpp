// `openmaster reference import DIR [--out FILE]`: an Open-H CMR Versius LeRobot dataset as a
// compact reference file of the operator-side metrics (per recording and hand: the five metrics,
// per 2-minute window too, and the hand- and tip-speed distributions) that
// `analyze --reference FILE` reads (analysis/reference.hpp).

#include <fmt/core.h>

#include <chrono>
#include <filesystem>
#include <string>

#include "analysis/reference.hpp"
#include "dataset/parquet.hpp"
#include "openmaster/command.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_reference {
namespace {

namespace fs = std::filesystem;

struct ImportArgs {
  std::string dir;
  std::string out;
  std::string group_key;
  double window_s = 120.0;
};

int run_import(const ImportArgs& a) {
  const fs::path out =
      a.out.empty()
          ? fs::path(fs::path(a.dir).lexically_normal().filename().string() + ".reference.json")
          : fs::path(a.out);
  analysis::ImportOptions opt;
  opt.window_s = a.window_s;
  opt.group_key = a.group_key;
  const auto t0 = std::chrono::steady_clock::now();
  analysis::ReferenceSet set;
  try {
    set = analysis::import_versius_reference(a.dir, opt);
    analysis::write_reference(set, out);
  } catch (const analysis::ReferenceError& e) {
    fmt::print(stderr, "openmaster {}\n", e.what());
    return 2;
  } catch (const dataset::parquet::Error& e) {
    fmt::print(stderr, "openmaster reference import {}: {}\n", a.dir, e.what());
    return 2;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::size_t hands = 0, windows = 0;
  for (const auto& r : set.recordings) {
    hands += r.hands.size();
    for (const auto& h : r.hands) windows += h.windows.size();
  }
  for (const std::string& n : set.notes) fmt::print("note: {}\n", n);
  fmt::print("wrote {}: {} recordings, {} hands, {} two-minute windows ({:.2f} s)\n", out.string(),
             set.recordings.size(), hands, windows, s);
  return 0;
}

const openmaster::cli::Registration kRegistration{
    "reference", "Reference sets for the operator-side metrics (import an Open-H dataset)",
    [](CLI::App& sub) {
      sub.require_subcommand(1);
      CLI::App* imp = sub.add_subcommand(
          "import", "Import an Open-H CMR Versius LeRobot dataset (v2.1 or v3.0) as a reference");
      auto args = std::make_shared<ImportArgs>();
      imp->add_option("dir", args->dir, "the dataset directory (meta/info.json, data/)")
          ->required();
      imp->add_option("--out", args->out,
                      "reference file to write (default: <dir name>.reference.json)");
      imp->add_option("--group-by", args->group_key,
                      "meta/episodes key grouping episodes into recordings (default: recording, "
                      "session or procedure where present, else one recording per episode)");
      imp->add_option("--window", args->window_s, "window of the per-window metrics, s")
          ->capture_default_str();
      imp->callback([args] {
        const int code = run_import(*args);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_reference
