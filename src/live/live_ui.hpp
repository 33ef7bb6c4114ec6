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

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <memory>
#include <string>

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
};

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

  LiveServer& server() { return *server_; }
  // Binds and starts; prints "live view on http://ADDR:PORT/ ..." on stdout (flushed).
  void start();
  void stop();
  [[nodiscard]] std::string url() const;

  // The commands this side applies (default: all). Any other is refused on the server thread
  // with a status message "refused <cmd>: not applied by <name> (<why>)" and counted. Call
  // before start().
  void accept_only(std::initializer_list<LiveCommandKind> kinds, std::string why);

  // Control side (one thread): the next page command, if any.
  bool poll(LiveCommand& out) noexcept { return commands_.try_pop(out); }
  [[nodiscard]] LiveUiStats stats() const;
  // One line for the end of a session: "live   N messages streamed, D dropped in the ring,
  // C connection(s), P page commands (R refused), F frames dropped for slow clients".
  [[nodiscard]] std::string summary_line() const;

 private:
  std::unique_ptr<LiveServer> server_;
  core::SpscRing<LiveCommand, 256> commands_;
  std::atomic<uint64_t> accepted_{0}, refused_{0}, ring_full_{0};
  std::string name_;
  uint32_t accepted_kinds_ = ~0U;  // bit per LiveCommandKind
  std::string refuse_why_;
};

}  // namespace openmaster::live
