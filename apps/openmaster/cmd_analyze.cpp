// `openmaster analyze SESSION.mcap [--out DIR] [--reference DIR]`: the paper's bench and in-vivo
// metrics from a recording, as summary.json and a self-contained report.html.

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "analysis/report.hpp"
#include "analysis/session_reader.hpp"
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

int run(const AnalyzeArgs& args) {
  if (!fs::exists(args.session)) {
    fmt::print(stderr, "openmaster analyze: {}: no such file\n", args.session);
    return 2;
  }
  analysis::SessionFileInfo info;
  analysis::SessionData data;
  try {
    data = analysis::read_session(args.session, &info);
  } catch (const analysis::SessionReadError& e) {
    fmt::print(stderr, "openmaster analyze: {}\n", e.what());
    return 2;
  }
  const analysis::SessionAnalysis result = analysis::analyze_session(data);

  analysis::ReferenceComparison comparison;
  bool have_reference = false;
  if (!args.reference.empty()) {
    std::vector<fs::path> files;
    if (!fs::is_directory(args.reference)) {
      fmt::print(stderr, "openmaster analyze: --reference {}: not a directory\n", args.reference);
      return 2;
    }
    for (const auto& e : fs::recursive_directory_iterator(args.reference)) {
      if (e.is_regular_file() && e.path().extension() == ".mcap") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    std::vector<analysis::SessionAnalysis> refs;
    for (std::size_t i = 0; i < files.size(); ++i) {
      progress(i, files.size(), files[i].filename().string());
      try {
        refs.push_back(analysis::analyze_session(analysis::read_session(files[i])));
      } catch (const analysis::SessionReadError& e) {
        fmt::print(stderr, "\nopenmaster analyze: reference skipped: {}\n", e.what());
      }
    }
    progress(files.size(), files.size(), "done");
    if (refs.empty()) {
      fmt::print(stderr, "openmaster analyze: --reference {}: no readable .mcap recordings\n",
                 args.reference);
      return 2;
    }
    comparison = analysis::compare_to_reference(result, refs);
    have_reference = true;
  }

  const fs::path out =
      args.out.empty() ? fs::path(args.session).parent_path() / "analysis" : fs::path(args.out);
  fs::create_directories(out);
  nlohmann::json doc = analysis::to_json(result, have_reference ? &comparison : nullptr);
  doc["source"] = {{"file", args.session},      {"messages", info.messages},
                   {"channels", info.channels}, {"truncated", info.truncated},
                   {"scenario", info.scenario}, {"seed", info.seed}};
  std::ofstream(out / "summary.json") << doc.dump(2) << "\n";
  std::ofstream(out / "report.html") << analysis::render_html(
      result, data, "OpenMaster session " + fs::path(args.session).filename().string(),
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
                     "directory of reference recordings for normalised operator metrics");
      sub.add_flag("--quiet", args->quiet, "do not print the table");
      sub.callback([args] {
        const int code = run(*args);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_analyze
