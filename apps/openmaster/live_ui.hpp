#pragma once
// The `--ui [ADDR:PORT]` attachment of the session commands: a record::LiveServer that mirrors a
// SessionRecorder's channels (same topics, schemas, ids and CDR bytes), serves the built page,
// and hands the page's commands (record::parse_live_command) to the control side through a
// lock-free ring. `sim` uses it; `console` and `follower` attach it the same way:
//
//   app::LiveUiOptions ui;                    // filled by add_live_ui_options(sub, ui)
//   SessionRecorder rec(...);
//   std::unique_ptr<app::LiveUi> live;
//   if (!app::open_live_ui(ui, source_dir, "openmaster console", live)) return 2;
//   if (live) { rec.attach_live(live->server()); live->start(); }   // prints the URL
//   (live->accept_only({...}, "why") first, where a side applies only some page commands)
//   ... control loop: rec.push(...) also streams; while (live && live->poll(cmd)) apply(cmd);
//
// The server thread parses client messages; refused ones are answered with a status message
// naming the problem and counted. poll() never blocks and never allocates.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <string>

#include "core/spsc_ring.hpp"
#include "follower/endpoint_adapter.hpp"
#include "record/live_commands.hpp"
#include "record/live_server.hpp"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace openmaster::app {

struct LiveUiOptions {
  bool enabled = false;                       // --ui given
  std::string listen = "127.0.0.1:8765";      // ADDR:PORT (port 0: any free port)
  bool allow_remote = false;                  // --allow-remote: permit a non-loopback address
  std::string web_dir;                        // --web: built page ("" = <build>/web)
  std::string models_dir;                     // --models ("" = <source>/models)
  std::size_t client_queue_bytes = 4u << 20;  // --ui-client-queue: per-client backlog, bytes
};

// Adds --ui [ADDR:PORT], --allow-remote and --web to a subcommand; returns the --ui option.
// Call finish_live_ui_options() in the callback (sets `enabled`, the default address).
CLI::Option* add_live_ui_options(CLI::App& sub, LiveUiOptions& options);
void finish_live_ui_options(const CLI::Option* ui, LiveUiOptions& options);

// Where `console --ui` / `follower --ui` record when no --out is given: runs/<UTC>-<command>.
std::filesystem::path default_ui_out_dir(const std::string& command);

// <build>/web next to <build>/apps/openmaster (cmake/OpenMasterWeb.cmake), or "" when not built.
std::filesystem::path default_web_dir();

struct LiveUiStats {
  uint64_t commands = 0;   // accepted page commands
  uint64_t refused = 0;    // refused page commands (bad JSON, bad field, ...)
  uint64_t ring_full = 0;  // accepted but dropped: the control side did not poll
};

class LiveUi {
 public:
  // Builds the server (not started). Throws std::invalid_argument on a bad or non-loopback
  // address without allow_remote, or a --web directory without index.html.
  LiveUi(const LiveUiOptions& options, const std::string& source_dir, const std::string& name);
  ~LiveUi();
  LiveUi(const LiveUi&) = delete;
  LiveUi& operator=(const LiveUi&) = delete;

  record::LiveServer& server() { return *server_; }
  // Binds and starts; prints "live view on http://ADDR:PORT/ ..." on stdout (flushed).
  void start();
  void stop();
  [[nodiscard]] std::string url() const;

  // The commands this side applies (default: all). Any other is refused on the server thread
  // with a status message "refused <cmd>: not applied by <name> (<why>)" and counted. Call
  // before start().
  void accept_only(std::initializer_list<record::LiveCommandKind> kinds, std::string why);

  // Control side (one thread): the next page command, if any.
  bool poll(record::LiveCommand& out) noexcept { return commands_.try_pop(out); }
  [[nodiscard]] LiveUiStats stats() const;
  // One line for the end of a session: "live   N messages streamed, D dropped in the ring,
  // C connection(s), P page commands (R refused), F frames dropped for slow clients".
  [[nodiscard]] std::string summary_line() const;

 private:
  std::unique_ptr<record::LiveServer> server_;
  core::SpscRing<record::LiveCommand, 256> commands_;
  std::atomic<uint64_t> accepted_{0}, refused_{0}, ring_full_{0};
  std::string name_;
  uint32_t accepted_kinds_ = ~0U;  // bit per record::LiveCommandKind
  std::string refuse_why_;
};

// The live view of a command: nullptr in `out` when --ui was not given. A bad address (not
// loopback without --allow-remote) or --web directory is printed as "NAME: why" on stderr and
// returns false (the command exits 2, before it opens any device or DDS participant).
bool open_live_ui(const LiveUiOptions& options, const std::string& source_dir,
                  const std::string& name, std::unique_ptr<LiveUi>& out);

// Page commands applied on one hand, counted.
struct LiveHandStats {
  uint64_t engage = 0, release = 0, disable = 0, estop = 0, scale = 0, scale_refused = 0, hand = 0;
};

// The page commands an endpoint adapter carries out (`sim` and `follower`): engage = enable a
// disabled adapter (engaging itself is the pedal's), disable, estop, scale (refused unless
// released, counted in scale_refused). Other kinds are left to the caller. Control thread;
// allocates nothing.
void apply_adapter_command(const record::LiveCommand& cmd, follower::EndpointAdapter& adapter,
                           int64_t now_ns, LiveHandStats& stats) noexcept;

}  // namespace openmaster::app
