#pragma once
// LiveUi: the `--ui` attachment of a session — a LiveServer that mirrors a session recorder's
// channels (same topics, schemas, ids and CDR bytes), serves the built page, and hands the page's
// commands (parse_live_command) to the control side through a lock-free ring.
//
//   live::LiveUi ui(options, source_dir, "openmaster console");
//   ui.accept_only({...}, "why");     // where a side applies only some page commands
//   recorder.attach_live(ui.server()); ui.start();             // prints the URL
//   ... control loop: while (ui.poll(cmd)) apply(cmd);
//
// The server thread parses client messages; refused ones are answered with a status message
// naming the problem and counted. poll() never blocks and never allocates.
//
// Access (live_access.hpp): each run makes a random 128-bit session token (or reads a fixed one
// from --ui-token-file) and prints the page URL with it; only a client that presents it may
// command, any other may view. --ui-readonly (and `replay --ui`, which does not use LiveUi) make
// no token: nobody may command. --allow-remote requires --ui-cert/--ui-key (TLS). Every command
// and refused connection is counted (access_json(), the `live.access` section of summary.json)
// and, once a SessionRecorder attached the server, recorded on /openmaster/live/commands.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/spsc_ring.hpp"
#include "live/live_commands.hpp"
#include "live/live_server.hpp"

namespace openmaster::live {

struct LiveUiOptions {
  bool enabled = false;                       // --ui given
  std::string listen = "127.0.0.1:8765";      // ADDR:PORT (port 0: any free port)
  bool allow_remote = false;                  // --allow-remote: permit a non-loopback address
  std::string web_dir;                        // --web: built page ("" = <build>/web)
  std::string models_dir;                     // --models ("" = <source>/models)
  std::size_t client_queue_bytes = 4u << 20;  // --ui-client-queue: per-client backlog, bytes
  bool read_only = false;                     // --ui-readonly: no client may command
  std::string token_file;                     // --ui-token-file: fixed token (32 hex digits)
  std::string tls_cert;                       // --ui-cert: PEM certificate (https/wss)
  std::string tls_key;                        // --ui-key: PEM private key
  std::vector<std::string> origins;           // --ui-origin: further accepted WebSocket origins
  std::vector<std::string> hosts;             // --ui-host: further accepted Host names
  LiveRateLimit rate_limit;                   // per-client commands
};

// <build>/web next to <build>/apps/openmaster (cmake/OpenMasterWeb.cmake), or "" when not built.
std::filesystem::path default_web_dir();

struct LiveUiStats {
  uint64_t commands = 0;   // accepted page commands
  uint64_t refused = 0;    // refused page commands (token, read-only, rate, bad field, not applied)
  uint64_t ring_full = 0;  // valid but dropped: the control side did not poll
};

class LiveUi {
 public:
  // Builds the server (not started). Throws std::invalid_argument on a bad or non-loopback
  // address without allow_remote, --allow-remote without --ui-cert/--ui-key, a --web directory
  // without index.html, or a --ui-token-file that does not hold a token (naming the file).
  LiveUi(const LiveUiOptions& options, const std::string& source_dir, const std::string& name);
  ~LiveUi();
  LiveUi(const LiveUi&) = delete;
  LiveUi& operator=(const LiveUi&) = delete;

  LiveServer& server() { return *server_; }
  // Binds and starts; prints "live view on http://ADDR:PORT/?token=HEX ..." on stdout (flushed):
  // the only place the token is shown.
  void start();
  void stop();
  // The page URL without the token (safe to record: summary.json).
  [[nodiscard]] std::string url() const;
  // The page URL with the token (`?token=HEX`); url() when view only.
  [[nodiscard]] std::string page_url() const;
  [[nodiscard]] bool read_only() const noexcept { return !token_.has_value(); }

  // The commands this side applies (default: all). Any other is refused on the server thread
  // with a status message "refused <cmd>: not applied by <name> (<why>)" and counted. Call
  // before start().
  void accept_only(std::initializer_list<LiveCommandKind> kinds, std::string why);

  // Control side (one thread): the next page command, if any.
  bool poll(LiveCommand& out) noexcept { return commands_.try_pop(out); }
  [[nodiscard]] LiveUiStats stats() const;
  // One line for the end of a session: "live   N messages streamed, D dropped in the ring,
  // C connection(s), P page commands (R refused[: reason n, …]), F frames dropped for slow
  // clients".
  [[nodiscard]] std::string summary_line() const;
  // The access figures for summary.json's `live` section: {"url", "tls", "read_only",
  // "rate_limit_hz", "rate_limit_burst", "accepted", "refused": {origin, host, token, read_only,
  // rate, validation, not_applied, not_polled}, "records_dropped", "peak_client_commands_per_s",
  // "clients": [{id, may_command, commands, refused}]} (origin/host count refused connections and
  // page requests, the rest refused commands).
  [[nodiscard]] nlohmann::json access_json() const;

 private:
  std::unique_ptr<LiveServer> server_;
  std::optional<LiveToken> token_;
  core::SpscRing<LiveCommand, 256> commands_;
  std::string name_;
  uint32_t accepted_kinds_ = ~0U;  // bit per LiveCommandKind
  std::string refuse_why_;
};

}  // namespace openmaster::live
