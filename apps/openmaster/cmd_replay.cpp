// `openmaster replay SESSION.mcap --ui [ADDR:PORT] [--speed X] [--loop]`: streams a recording
// with its original timing into the live server, so the live page (and Foxglove) show it. View
// only: a recording cannot be commanded, so no client is offered clientPublish and every
// publication is refused (counted, reason read_only). The Host/Origin gates apply as in a live
// session; --allow-remote requires --ui-cert/--ui-key (TLS).

#include <fmt/core.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "live/live_replay.hpp"
#include "live/live_server.hpp"
#include "live/live_ui.hpp"
#include "openmaster/command.hpp"
#include "record/mcap_reader.hpp"

// In a namespace of its own: the commands are compiled several to a unit (apps/CMakeLists.txt).
namespace openmaster::cmd_replay {
namespace {

namespace fs = std::filesystem;
using namespace openmaster;

struct ReplayArgs {
  std::string session;
  std::string ui;
  bool ui_given = false;
  double speed = 1.0;
  bool loop = false;
  bool allow_remote = false;
  std::string web;
  std::string models;
  std::string tls_cert, tls_key;
  std::vector<std::string> origins, hosts;
  double duration_s = 0.0;
  double linger_s = 0.0;
};

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int /*sig*/) { g_stop.store(true); }

int run(const ReplayArgs& args) {
  if (!args.ui_given) {
    fmt::print(stderr,
               "openmaster replay: nothing to do without --ui [ADDR:PORT] (the live view is the "
               "only replay target)\n");
    return 2;
  }
  record::McapReader reader;
  const record::McapStatus st = reader.open(args.session);
  if (!st.ok()) {
    fmt::print(stderr, "openmaster replay: {}: {}\n", args.session, st.message);
    return 2;
  }
  if (!reader.has_summary()) {
    fmt::print(stderr, "openmaster replay: {}: no usable summary ({}); using a scan\n",
               args.session, reader.summary_status().message);
  }

  live::LiveServerConfig cfg;
  live::parse_listen_address(args.ui, cfg);
  cfg.allow_remote = args.allow_remote;
  cfg.static_dir = args.web.empty() ? live::default_web_dir().string() : args.web;
  cfg.models_dir =
      args.models.empty() ? std::string(OPENMASTER_SOURCE_DIR) + "/models" : args.models;
  cfg.name = "openmaster replay";
  cfg.read_only = true;  // never commands
  cfg.tls_cert_file = args.tls_cert;
  cfg.tls_key_file = args.tls_key;
  cfg.allowed_origins = args.origins;
  cfg.allowed_hosts = args.hosts;
  if (!cfg.static_dir.empty() && !fs::is_regular_file(fs::path(cfg.static_dir) / "index.html")) {
    fmt::print(stderr, "openmaster replay: --web {}: no index.html\n", cfg.static_dir);
    return 2;
  }

  live::LiveServer server(record::SchemaCatalogue::standard(), cfg);
  const auto channel_map = live::advertise_recording(reader, server);
  try {
    server.start();
  } catch (const std::invalid_argument& e) {  // address, --allow-remote without TLS, cert/key
    fmt::print(stderr, "openmaster replay: {}\n", e.what());
    return 2;
  }
  const std::string host =
      cfg.address.find(':') != std::string::npos ? "[" + cfg.address + "]" : cfg.address;
  const char* s = server.tls() ? "s" : "";
  fmt::print(
      "openmaster replay: {} ({} channels, {} messages, {:.3f} s) on http{}://{}:{}/ and "
      "ws{}://{}:{}/ (view only; foxglove.sdk.v1, foxglove.websocket.v1){}\n",
      args.session, channel_map.size(), reader.statistics().message_count,
      static_cast<double>(reader.statistics().message_end_time -
                          reader.statistics().message_start_time) *
          1e-9,
      s, host, server.port(), s, host, server.port(),
      cfg.static_dir.empty() ? " — no page built" : "");
  std::fflush(stdout);

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::thread timer;
  if (args.duration_s > 0.0) {
    timer = std::thread([d = args.duration_s] {
      const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(d);
      while (!g_stop.load() && std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      g_stop.store(true);
    });
  }
  live::LiveReplayOptions opt;
  opt.speed = args.speed;
  opt.loop = args.loop;
  const live::LiveReplayReport rep =
      live::replay_recording(reader, server, channel_map, opt, g_stop);
  // Let the last frames reach the clients, then keep serving the page until asked to stop.
  const auto linger_end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(args.linger_s);
  while (!g_stop.load() && std::chrono::steady_clock::now() < linger_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  g_stop.store(true);
  if (timer.joinable()) timer.join();
  const live::LiveServerStats ls = server.stats();
  server.stop();
  uint64_t client_drops = 0;
  for (const auto& c : ls.clients) client_drops += c.frames_dropped;
  uint64_t refused = 0;
  for (const uint64_t n : ls.access.refused) refused += n;
  fmt::print(
      "openmaster replay: {} messages published in {} pass(es), {} dropped in the ring, "
      "{} WebSocket connection(s), {} frames dropped for slow clients, {} client "
      "publication(s) or connection(s) refused{}\n",
      rep.messages, rep.passes, rep.dropped + ls.dropped_producer, ls.connections, client_drops,
      refused, rep.status.ok() ? std::string() : "; file problem: " + rep.status.message);
  return rep.status.ok() ? 0 : 1;
}

const openmaster::cli::Registration kRegistration{
    "replay", "Stream a recorded session into the live view (browser page, Foxglove)",
    [](CLI::App& sub) {
      auto args = std::make_shared<ReplayArgs>();
      sub.add_option("session", args->session, "Recording (.mcap)")->required();
      auto* ui = sub.add_option("--ui", args->ui,
                                "Serve the live view on ADDR:PORT (default 127.0.0.1:8765; port 0 "
                                "picks a free one)")
                     ->expected(0, 1);
      sub.add_option("--speed", args->speed, "Playback rate, x real time")
          ->check(CLI::PositiveNumber);
      sub.add_flag("--loop", args->loop, "Repeat the recording until stopped");
      sub.add_flag("--allow-remote", args->allow_remote,
                   "Serve the view to other hosts (a non-loopback --ui address); requires "
                   "--ui-cert and --ui-key (TLS)");
      sub.add_option("--ui-cert", args->tls_cert, "TLS certificate (PEM): https/wss");
      sub.add_option("--ui-key", args->tls_key, "TLS private key (PEM) of --ui-cert");
      sub.add_option("--ui-origin", args->origins,
                     "Further accepted WebSocket origin, e.g. https://app.foxglove.dev");
      sub.add_option("--ui-host", args->hosts, "Further accepted Host name of this machine");
      sub.add_option("--web", args->web, "Directory of the built page (default <build>/web)");
      sub.add_option("--models", args->models, "Directory served as /models/ (URDFs)");
      sub.add_option("--duration", args->duration_s, "Stop after this many seconds (0: no limit)");
      sub.add_option("--linger", args->linger_s,
                     "After the last message keep serving this many seconds (0: exit)");
      sub.callback([args, ui] {
        args->ui_given = ui->count() > 0;
        if (args->ui_given && args->ui.empty()) args->ui = "127.0.0.1:8765";
        const int code = run(*args);
        if (code != 0) throw openmaster::cli::ExitCode{code};
      });
    }};

}  // namespace
}  // namespace openmaster::cmd_replay
