// `openmaster sim`: a whole simulated bimanual teleoperation session in one command, recorded to
// MCAP, analysed, summarised on the terminal and in summary.json.

#include <fmt/core.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>

#include "analysis/report.hpp"
#include "analysis/session_reader.hpp"
#include "core/config.hpp"
#include "core/realtime.hpp"
#include "link/fault_stage.hpp"
#include "openmaster/command.hpp"
#include "openmaster/envelope_check.hpp"
#include "openmaster/live_ui.hpp"
#include "session/sim_session.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_sim {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

struct SimArgs {
  std::string scenario = "bench";
  std::string scene = "bench";  // the simulated patient side: bench | practice
  double duration_s = 0.0;
  uint64_t seed = 1;
  std::string out;
  bool realtime = false;
  std::string config;
  double follower_tau_s = -1.0;
  bool dump_config = false;
  std::string inject;
  int rt_priority = 0;  // SCHED_FIFO priority of the session thread (0: off)
  live::LiveUiOptions ui;
};

std::atomic<bool> g_stop{false};
extern "C" void on_sim_signal(int /*sig*/) { g_stop.store(true); }

std::string timestamp_dir() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", &tm);
  return buf;
}

// summary.json: the analysis plus the session's own figures (loops, recording, link, faults,
// adapters, and the live view's when there was one).
nlohmann::json summary_json(const SimArgs& args, const session::SimSessionOptions& o,
                            const session::SimSessionResult& r,
                            const analysis::SessionAnalysis& result,
                            const analysis::SessionFileInfo& info, const live::LiveUi* live,
                            const live::LiveServerStats& live_stats,
                            const live::LiveUiStats& page_stats) {
  nlohmann::json doc = analysis::to_json(result);
  doc["scenario"] = args.scenario;
  doc["scene"] = o.config.follower_world.practice.enabled ? "practice" : "bench";
  doc["seed"] = args.seed;
  doc["realtime_factor"] = r.realtime_factor;
  doc["simulated_s"] = r.simulated_s;
  doc["wall_s"] = r.wall_s;
  doc["missed_deadlines"] = r.missed_deadlines;
  if (r.practice_ran) {
    // The practice scenario's scripted operator: what it did (ground truth beside the task
    // metrics, which come from the recording).
    for (std::size_t a = 0; a < 2; ++a) {
      const session::PracticeOperatorTruth& t = r.practice[a];
      doc["practice_operator"][a == 0 ? "right" : "left"] = {
          {"phase", t.phase},      {"done", t.done},         {"failed", t.failed},
          {"done_s", t.done_s},    {"attempts", t.attempts}, {"placed", t.placed},
          {"clutches", t.clutches}};
    }
  }
  for (std::size_t k = 0; k < 2; ++k) {
    nlohmann::json& loop = doc["loops"][k == 0 ? "console_200hz" : "follower_1khz"];
    loop = {{"missed_deadlines", r.missed_by_loop[k]},
            {"overruns", r.overruns_by_loop[k]},
            {"max_late_ms", r.max_late_ms_by_loop[k]}};
    // Paced: wake-up lateness relative to the run's earliest wake (session/slot_monitor.hpp).
    const session::LatenessFigures& w = r.lateness_by_loop[k];
    if (w.samples > 0) {
      loop["wake_late_ms"] = {{"p50", static_cast<double>(w.p50_ns) * 1e-6},
                              {"p99", static_cast<double>(w.p99_ns) * 1e-6},
                              {"max", static_cast<double>(w.max_ns) * 1e-6},
                              {"samples", w.samples},
                              {"out_of_range", w.out_of_range}};
    }
  }
  doc["recording"] = {{"file", r.recording.string()},
                      {"messages", r.recorded},
                      {"dropped", r.record_dropped},
                      {"read_back", info.messages}};
  doc["link"] = {{"published", r.link_published}, {"delivered", r.link_delivered}};
  const link::FaultStats& lf = r.link_faults;
  doc["link"]["inject"] = link::to_fault_spec(o.config.link_fault);
  doc["link"]["fault"] = {{"pushed", lf.pushed},
                          {"delivered", lf.delivered},
                          {"in_flight", r.link_fault_in_flight},
                          {"lost", lf.lost()},
                          {"lost_random", lf.lost_random},
                          {"lost_burst", lf.lost_burst},
                          {"lost_stopped", lf.lost_stopped},
                          {"lost_overflow", lf.lost_overflow},
                          {"duplicated", lf.duplicated},
                          {"reordered", lf.reordered},
                          {"corrupted", lf.corrupted()},
                          {"restarts", lf.restarts},
                          {"clock_steps", lf.clock_steps}};
  doc["follower_lag_ms"] = r.follower_lag_s * 1e3;
  doc["unsafe_overrides"] = session::overrides_json(o.unsafe_overrides);
  for (std::size_t a = 0; a < 2; ++a) {
    doc["adapter"][a == 0 ? "right" : "left"] = {{"alignment_F_W", r.alignment_F_W[a]},
                                                 {"scale", r.scale[a]}};
  }
  if (live) {
    nlohmann::json clients = nlohmann::json::array();
    uint64_t client_drops = 0;
    for (const auto& c : live_stats.clients) {
      client_drops += c.frames_dropped;
      clients.push_back({{"id", c.client_id},
                         {"subprotocol", c.subprotocol},
                         {"frames_sent", c.frames_sent},
                         {"frames_dropped", c.frames_dropped},
                         {"subscriptions", c.subscriptions}});
    }
    nlohmann::json hands;
    for (std::size_t a = 0; a < 2; ++a) {
      const session::LiveHandStats& h = r.live[a];
      hands[a == 0 ? "right" : "left"] = {
          {"engage", h.engage}, {"release", h.release}, {"disable", h.disable},
          {"estop", h.estop},   {"scale", h.scale},     {"scale_refused", h.scale_refused},
          {"hand", h.hand}};
    }
    doc["live"] = {{"url", live->url()},
                   {"published", live_stats.published},
                   {"dropped_producer", live_stats.dropped_producer},
                   {"connections", live_stats.connections},
                   {"clients_at_end", clients},
                   {"client_frames_dropped", client_drops},
                   {"page_commands", page_stats.commands},
                   {"page_refused", page_stats.refused},
                   {"commands", hands},
                   {"access", live->access_json()}};
  }
  for (const char* side : {"right", "left"}) {
    if (doc.contains(side)) doc[side]["missed_deadlines"] = r.missed_deadlines;
  }
  return doc;
}

int run(const SimArgs& args) {
  session::SimSessionOptions o;
  if (!session::parse_scenario(args.scenario, o.scenario)) {
    fmt::print(stderr,
               "openmaster sim: --scenario {}: expected bench, clutch, procedure, hands-on or "
               "practice\n",
               args.scenario);
    return 2;
  }
  o.duration_s = args.duration_s;
  o.seed = args.seed;
  o.realtime = args.realtime;
  o.follower_tau_s = args.follower_tau_s;
  o.source_dir = OPENMASTER_SOURCE_DIR;
  std::vector<std::string> named_overrides;  // the file's `unsafe_overrides:`
  if (!args.config.empty()) core::apply_file(o.config, args.config, &named_overrides);
  if (args.scene == "practice" || o.scenario == session::Scenario::kPractice) {
    o.config.follower_world.practice.enabled = true;
  }
  if (!args.inject.empty()) {
    try {
      o.config.link_fault = link::parse_fault_spec(args.inject);
    } catch (const std::invalid_argument& e) {
      fmt::print(stderr, "openmaster sim: --inject {}: {}\n", args.inject, e.what());
      return 2;
    }
  }
  o.unsafe_overrides =
      app::enforce_envelope_or_exit(o.config, named_overrides, args.config, "openmaster sim");
  if (args.dump_config) {
    fmt::print("{}{}", core::to_yaml(o.config), session::overrides_yaml(named_overrides));
    return 0;
  }
  o.out_dir = args.out.empty() ? fs::path("runs") / timestamp_dir() : fs::path(args.out);

  std::unique_ptr<live::LiveUi> live;
  if (!app::open_live_ui(args.ui, o.source_dir, "openmaster sim", live)) return 2;
  if (live) {
    o.live = live.get();
    o.stop = &g_stop;
    std::signal(SIGINT, on_sim_signal);
    std::signal(SIGTERM, on_sim_signal);
  }
  fmt::print("OpenMaster simulated session: scenario {}, seed {}, {}{}\n", args.scenario, args.seed,
             args.realtime || live ? "paced to wall clock" : "headless",
             o.config.link_fault.any() ? ", link faults " + link::to_fault_spec(o.config.link_fault)
                                       : std::string());
  // The session's control thread (both loops) on SCHED_FIFO; the live server's thread puts
  // itself back to time-sharing when it starts.
  if (args.rt_priority > 0) core::set_realtime_priority("openmaster sim", args.rt_priority);
  const session::SimSessionResult r = session::run_sim_session(o);
  live::LiveServerStats live_stats;
  live::LiveUiStats page_stats;
  if (live) {
    live_stats = live->server().stats();
    page_stats = live->stats();
    live->stop();
  }

  analysis::SessionFileInfo info;
  const analysis::SessionData data = analysis::read_session(r.recording, &info);
  const analysis::SessionAnalysis result = analysis::analyze_session(data);
  nlohmann::json doc = summary_json(args, o, r, result, info, live.get(), live_stats, page_stats);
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
  if (args.realtime || live) {
    fmt::print(
        "loops     console 200 Hz: {} missed ({} overruns, max late {:.2f} ms); follower 1 kHz: "
        "{} missed ({} overruns, max late {:.2f} ms)\n",
        r.missed_by_loop[0], r.overruns_by_loop[0], r.max_late_ms_by_loop[0], r.missed_by_loop[1],
        r.overruns_by_loop[1], r.max_late_ms_by_loop[1]);
  }
  if (live) {
    fmt::print(
        "live      {} messages streamed, {} dropped in the ring, {} connection(s), {} page "
        "commands ({} refused), {} frames dropped for slow clients\n",
        live_stats.published, live_stats.dropped_producer, live_stats.connections,
        page_stats.commands, page_stats.refused,
        doc["live"]["client_frames_dropped"].get<uint64_t>());
  }
  if (o.config.link_fault.any()) {
    const link::FaultStats& lf = r.link_faults;
    fmt::print(
        "faults    {}: {} lost ({} random, {} burst, {} stopped), {} duplicated, {} reordered, "
        "{} corrupted, {} restarts, {} clock steps; {} passed, {} in flight at the end\n",
        link::to_fault_spec(o.config.link_fault), lf.lost(), lf.lost_random, lf.lost_burst,
        lf.lost_stopped, lf.duplicated, lf.reordered, lf.corrupted(), lf.restarts, lf.clock_steps,
        lf.delivered, r.link_fault_in_flight);
  }
  const bool ok = r.record_dropped == 0 && info.messages == r.recorded && !info.truncated;
  return ok ? 0 : 1;
}

const openmaster::cli::Registration kRegistration{
    "sim",
    "Run a simulated bimanual teleoperation session (console + follower), record and analyse it",
    [](CLI::App& sub) {
      auto args = std::make_shared<SimArgs>();
      sub.add_option("--scenario", args->scenario,
                     "bench | clutch | procedure | hands-on (held still, pedals up: drive it "
                     "from the --ui page) | practice (the practice scene's pick-and-place and "
                     "retraction by a scripted operator; with --ui, by you)")
          ->capture_default_str();
      sub.add_option("--scene", args->scene,
                     "the simulated patient side: bench (straight instruments, a rigid phantom) "
                     "| practice (instruments with a wrist and jaws, pieces, a soft sac; "
                     "follower_world.practice)")
          ->check(CLI::IsMember({"bench", "practice"}))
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
      sub.add_option("--inject", args->inject,
                     "link faults between console and follower, e.g. "
                     "'burst=40@2.5s,loss=0.01,seed=3' (README: fault spec)");
      sub.add_option("--rt-priority", args->rt_priority,
                     "SCHED_FIFO priority of the session thread (console and follower loops; "
                     "0: off)")
          ->check(CLI::Range(0, 99));
      sub.add_flag("--dump-config", args->dump_config,
                   "print the effective configuration and exit");
      CLI::Option* ui = app::add_live_ui_options(sub, args->ui);
      sub.callback([args, ui] {
        app::finish_live_ui_options(ui, args->ui);
        const int code = run(*args);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_sim
