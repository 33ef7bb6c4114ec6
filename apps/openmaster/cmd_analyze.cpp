// `openmaster analyze SESSION.mcap [--out DIR] [--reference DIR]`: the paper's bench and in-vivo
// metrics from a recording, as summary.json and a self-contained report.html.

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "analysis/reference.hpp"
#include "analysis/report.hpp"
#include "analysis/session_reader.hpp"
#include "dataset/parquet.hpp"
#include "openmaster/command.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_analyze {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

struct AnalyzeArgs {
  std::string session;
  std::string out;
  std::string reference;
  bool quiet = false;
};

void progress(std::size_t done, std::size_t total, const std::string& what) {
  if (total < 2 || isatty(STDERR_FILENO) == 0) return;
  const int width = 30;
  const int filled = static_cast<int>(width * done / total);
  fmt::print(stderr, "\r[{}{}] {}/{} {:<40.40}", std::string(static_cast<std::size_t>(filled), '#'),
             std::string(static_cast<std::size_t>(width - filled), '.'), done, total, what);
  if (done == total) fmt::print(stderr, "\n");
}

// Analyses a recording one hand at a time (analysis::SessionStream: only one hand's series in
// memory); with `sections`, renders each hand's report section while its series are at hand.
analysis::SessionAnalysis analyze_streamed(
    analysis::SessionStream& stream, std::vector<std::string>* sections,
    const analysis::ReferenceComparison* reference,
    std::vector<std::vector<analysis::FiveMetrics>>* windows = nullptr) {
  analysis::SessionAnalysis result;
  result.notes = stream.session().notes;
  result.true_follower_lag_s = stream.session().true_follower_lag_s;
  analysis::HandData hand;  // each hand in the buffers of the one before
  for (std::size_t h = 0; h < stream.session().hands.size(); ++h) {
    stream.take_hand(h, hand);
    result.hands.push_back(analysis::analyze_hand(hand));
    if (windows != nullptr) {  // the session's own spread: its 2-minute windows
      windows->push_back(
          analysis::window_metrics(hand, analysis::AnalysisOptions{}.operator_side, 120.0));
    }
    if (sections != nullptr) {
      sections->push_back(analysis::render_hand_html(result.hands.back(), hand, reference));
    }
  }
  if (stream.session().practice.any()) {
    result.has_task = true;
    result.task = analysis::analyze_task(stream.session().practice);
  }
  return result;
}

// The reference recordings under `dir`: their hands' operator metrics, windows and speeds (one
// hand's series in memory at a time); empty (and a message) when there are none.
analysis::ReferenceSet reference_recordings(const std::string& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file() && e.path().extension() == ".mcap") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  analysis::ReferenceSet set;
  set.source = dir;
  set.kind = "openmaster recordings";
  const analysis::AnalysisOptions defaults;
  for (std::size_t i = 0; i < files.size(); ++i) {
    progress(i, files.size(), files[i].filename().string());
    try {
      analysis::SessionStream stream(files[i]);
      analysis::ReferenceRecording rec;
      rec.id = files[i].string();
      analysis::HandData hand;
      for (std::size_t h = 0; h < stream.session().hands.size(); ++h) {
        stream.take_hand(h, hand);
        if (!hand.has_master()) continue;
        rec.hands.push_back(analysis::reference_hand(hand, defaults.operator_side, set.window_s));
      }
      set.recordings.push_back(std::move(rec));
    } catch (const analysis::SessionReadError& e) {
      fmt::print(stderr, "\nopenmaster analyze: reference skipped: {}\n", e.what());
    }
  }
  progress(files.size(), files.size(), "done");
  if (set.recordings.empty()) {
    fmt::print(stderr, "openmaster analyze: --reference {}: no readable .mcap recordings\n", dir);
  }
  return set;
}

// --reference: a reference file (reference import), a LeRobot dataset (imported here) or a
// directory of OpenMaster recordings.
bool load_reference(const std::string& where, analysis::ReferenceSet& set) {
  try {
    if (fs::is_regular_file(where)) {
      set = analysis::read_reference(where);
    } else if (fs::exists(fs::path(where) / "meta/info.json")) {
      set = analysis::import_versius_reference(where);
    } else if (fs::is_directory(where)) {
      set = reference_recordings(where);
    } else {
      fmt::print(stderr, "openmaster analyze: --reference {}: no such file or directory\n", where);
      return false;
    }
  } catch (const analysis::ReferenceError& e) {
    fmt::print(stderr, "openmaster analyze: --reference: {}\n", e.what());
    return false;
  } catch (const dataset::parquet::Error& e) {
    fmt::print(stderr, "openmaster analyze: --reference {}: {}\n", where, e.what());
    return false;
  }
  for (const std::string& n : set.notes)
    fmt::print(stderr, "openmaster analyze: reference: {}\n", n);
  return !set.recordings.empty();
}

int run(const AnalyzeArgs& args) {
  if (!fs::exists(args.session)) {
    fmt::print(stderr, "openmaster analyze: {}: no such file\n", args.session);
    return 2;
  }
  // The references first: a hand's report section draws their speed distributions.
  analysis::ReferenceSet refs;
  const bool have_reference = !args.reference.empty();
  if (have_reference && !load_reference(args.reference, refs)) return 2;
  // What a section takes from the comparison (the references' speeds) does not depend on this
  // session, and a section draws it only for a hand with master-state data.
  analysis::SessionAnalysis with_master;
  with_master.hands.emplace_back().has_master = true;
  const analysis::ReferenceComparison speeds =
      have_reference ? analysis::compare_to_reference(with_master, refs)
                     : analysis::ReferenceComparison{};

  analysis::SessionFileInfo info;
  analysis::SessionAnalysis result;
  std::vector<std::vector<analysis::FiveMetrics>> windows;
  std::vector<std::string> sections;
  try {
    analysis::SessionStream stream(args.session, &info);
    result = analyze_streamed(stream, &sections, have_reference ? &speeds : nullptr,
                              have_reference ? &windows : nullptr);
  } catch (const analysis::SessionReadError& e) {
    fmt::print(stderr, "openmaster analyze: {}\n", e.what());
    return 2;
  }
  analysis::ReferenceComparison comparison;
  if (have_reference) comparison = analysis::compare_to_reference(result, refs, &windows);

  const fs::path out =
      args.out.empty() ? fs::path(args.session).parent_path() / "analysis" : fs::path(args.out);
  fs::create_directories(out);
  nlohmann::json doc = analysis::to_json(result, have_reference ? &comparison : nullptr);
  doc["source"] = {{"file", args.session},      {"messages", info.messages},
                   {"channels", info.channels}, {"truncated", info.truncated},
                   {"scenario", info.scenario}, {"seed", info.seed}};
  std::ofstream(out / "summary.json") << doc.dump(2) << "\n";
  std::ofstream(out / "report.html") << analysis::assemble_html(
      result, sections, "OpenMaster session " + fs::path(args.session).filename().string(),
      have_reference ? &comparison : nullptr);
  if (!args.quiet) {
    fmt::print("{}", analysis::render_table(result));
    fmt::print("wrote {} and {}\n", (out / "summary.json").string(),
               (out / "report.html").string());
  }
  return 0;
}

const openmaster::cli::Registration kRegistration{
    "analyze", "Analyse a session recording: tracking, clutch, timing, wrist, operator metrics",
    [](CLI::App& sub) {
      auto args = std::make_shared<AnalyzeArgs>();
      sub.add_option("session", args->session, "the session recording (.mcap)")->required();
      sub.add_option("--out", args->out, "output directory (default: <session dir>/analysis)");
      sub.add_option("--reference", args->reference,
                     "reference for the normalised operator metrics: a reference file "
                     "(reference import), a LeRobot dataset or a directory of recordings");
      sub.add_flag("--quiet", args->quiet, "do not print the table");
      sub.callback([args] {
        const int code = run(*args);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_analyze
