#include "openmaster/live_ui.hpp"

#include <fmt/core.h>
#include <CLI/CLI.hpp>

#include <array>
#include <cstdio>
#include <ctime>
#include <stdexcept>
#include <utility>

namespace openmaster::app {

namespace fs = std::filesystem;

CLI::Option* add_live_ui_options(CLI::App& sub, live::LiveUiOptions& o) {
  CLI::Option* ui =
      sub.add_option("--ui", o.listen,
                     "Serve the live view (page + Foxglove WebSocket) on ADDR:PORT (default "
                     "127.0.0.1:8765; port 0 picks a free one); implies pacing to wall clock")
          ->expected(0, 1);
  sub.add_flag("--allow-remote", o.allow_remote,
               "Serve the live view to other hosts (a non-loopback --ui address); requires "
               "--ui-cert and --ui-key (TLS)");
  sub.add_option("--web", o.web_dir, "Directory of the built page (default <build>/web)");
  sub.add_option("--ui-client-queue", o.client_queue_bytes,
                 "Per-client send backlog of the live view before its frames are dropped, bytes")
      ->capture_default_str();
  sub.add_flag("--ui-readonly", o.read_only,
               "View only: no client may command (no session token, no clientPublish)");
  sub.add_option("--ui-token-file", o.token_file,
                 "Fixed session token for commands: a file holding 32 hex digits (default: a "
                 "random token each run, printed in the page URL)");
  sub.add_option("--ui-cert", o.tls_cert, "TLS certificate (PEM) of the live view: https/wss");
  sub.add_option("--ui-key", o.tls_key, "TLS private key (PEM) of --ui-cert");
  sub.add_option("--ui-origin", o.origins,
                 "Further accepted WebSocket origin, e.g. https://app.foxglove.dev (repeatable)");
  sub.add_option("--ui-host", o.hosts,
                 "Further accepted Host name of this machine, e.g. console.lab (repeatable)");
  return ui;
}

void finish_live_ui_options(const CLI::Option* ui, live::LiveUiOptions& o) {
  o.enabled = ui != nullptr && ui->count() > 0;
  if (o.listen.empty()) o.listen = "127.0.0.1:8765";  // a bare --ui
}

bool open_live_ui(const live::LiveUiOptions& options, const std::string& source_dir,
                  const std::string& name, std::unique_ptr<live::LiveUi>& out) {
  out.reset();
  if (!options.enabled) return true;
  try {
    out = std::make_unique<live::LiveUi>(options, source_dir, name);
  } catch (const std::exception& e) {  // address, --allow-remote without TLS, --web, token
    fmt::print(stderr, "{}: {}\n", name, e.what());
    return false;
  }
  return true;
}

fs::path default_ui_out_dir(const std::string& command) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::array<char, 32> buf{};
  std::strftime(buf.data(), buf.size(), "%Y%m%dT%H%M%SZ", &tm);
  return fs::path("runs") / (std::string(buf.data()) + "-" + command);
}

}  // namespace openmaster::app
