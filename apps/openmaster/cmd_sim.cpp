// `openmaster sim`: a whole simulated bimanual teleoperation session in one command, recorded to
// MCAP, analysed, summarised on the terminal and in summary.json.

#include <fmt/core.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>

#include "analysis/report.hpp"
#include "analysis/session_reader.hpp"
#include "core/config.hpp"
#include "openmaster/command.hpp"
#include "openmaster/sim_session.hpp"

namespace {

namespace fs = std::filesystem;
using namespace openmaster;

struct SimArgs {
  std::string scenario = "bench";
  double duration_s = 0.0;
  uint64_t seed = 1;
  std::string out;
  bool realtime = false;
  std::string config;
  double follower_tau_s = -1.0;
  bool dump_config = false;
};

std::string timestamp_dir() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

int run(const SimArgs& args) {
  app::SimSessionOptions o;
  if (args.scenario == "bench") {
    o.scenario = app::Scenario::kBench;
  } else if (args.scenario == "clutch") {
    o.scenario = app::Scenario::kClutch;
  } else if (args.scenario == "procedure") {
    o.scenario = app::Scenario::kProcedure;
  } else {
    fmt::print(stderr, "openmaster sim: --scenario {}: expected bench, clutch or procedure\n",
               args.scenario);
    return 2;
  }
  o.duration_s = args.duration_s;
  o.seed = args.seed;
  o.realtime = args.realtime;
  o.follower_tau_s = args.follower_tau_s;
  o.source_dir = OPENMASTER_SOURCE_DIR;
  if (!args.config.empty()) core::apply_file(o.config, args.config);
  if (args.dump_config) {
    fmt::print("{}", core::to_yaml(o.config));
    return 0;
  }
  o.out_dir = args.out.empty() ? fs::path("runs") / timestamp_dir() : fs::path(args.out);

  fmt::print("OpenMaster simulated session: scenario {}, seed {}, {}\n", args.scenario, args.seed,
             args.realtime ? "paced to wall clock" : "headless");
  const app::SimSessionResult r = app::run_sim_session(o);

  analysis::SessionFileInfo info;
  const analysis::SessionData data = analysis::read_session(r.recording, &info);
  const analysis::SessionAnalysis result = analysis::analyze_session(data);
  nlohmann::json doc = analysis::to_json(result);
  doc["scenario"] = args.scenario;
  doc["seed"] = args.seed;
  doc["realtime_factor"] = r.realtime_factor;
  doc["simulated_s"] = r.simulated_s;
  doc["wall_s"] = r.wall_s;
  doc["missed_deadlines"] = r.missed_deadlines;
  doc["recording"] = {{"file", r.recording.string()},
                      {"messages", r.recorded},
                      {"dropped", r.record_dropped},
                      {"read_back", info.messages}};
  doc["link"] = {{"published", r.link_published}, {"delivered", r.link_delivered}};
  doc["follower_lag_ms"] = r.follower_lag_s * 1e3;
  for (const char* side : {"right", "left"}) {
    if (doc.contains(side)) doc[side]["missed_deadlines"] = r.missed_deadlines;
  }
  std::ofstream(o.out_dir / "summary.json") << doc.dump(2) << "\n";
  std::ofstream(o.out_dir / "report.html") << analysis::render_html(
      result, data, "OpenMaster simulated session (" + args.scenario + ")");

  fmt::print("{}", analysis::render_table(result));
  fmt::print(
      "session   {:.1f} s simulated in {:.1f} s wall ({:.1f}x real time), missed deadlines {}\n"
      "recording {} messages written, {} dropped, {} read back: {}\n"
      "link      {} master states published, {} delivered\n"
      "outputs   {}/summary.json, report.html\n",
      r.simulated_s, r.wall_s, r.realtime_factor, r.missed_deadlines, r.recorded, r.record_dropped,
      info.messages, r.recording.string(), r.link_published, r.link_delivered, o.out_dir.string());
  const bool ok = r.record_dropped == 0 && info.messages == r.recorded && !info.truncated;
  return ok ? 0 : 1;
}

const openmaster::cli::Registration kRegistration{
    "sim",
    "Run a simulated bimanual teleoperation session (console + follower), record and analyse it",
    [](CLI::App& sub) {
      auto args = std::make_shared<SimArgs>();
      sub.add_option("--scenario", args->scenario, "bench | clutch | procedure")
          ->capture_default_str();
      sub.add_option(
          "--duration", args->duration_s,
          "simulated seconds (0: the scenario's own length; bench: split over its 4 motions)");
      sub.add_option("--seed", args->seed, "seed of the simulated unit and operator")
          ->capture_default_str();
      sub.add_option("--out", args->out, "output directory (default runs/<timestamp>/)");
      sub.add_flag("--realtime", args->realtime,
                   "pace to wall clock (default: as fast as possible)");
      sub.add_option("--config", args->config, "YAML overrides (see --dump-config)");
      sub.add_option("--follower-tau", args->follower_tau_s,
                     "follower target time constant, s (0: fast response)");
      sub.add_flag("--dump-config", args->dump_config,
                   "print the effective configuration and exit");
      sub.callback([args] {
        const int code = run(*args);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
