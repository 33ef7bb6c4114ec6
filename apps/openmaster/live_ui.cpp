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

CLI::Option* add_live_ui_options(CLI::App& sub, LiveUiOptions& o) {
  CLI::Option* ui =
      sub.add_option("--ui", o.listen,
                     "Serve the live view (page + Foxglove WebSocket) on ADDR:PORT (default "
                     "127.0.0.1:8765; port 0 picks a free one); implies pacing to wall clock")
          ->expected(0, 1);
  sub.add_flag("--allow-remote", o.allow_remote,
               "Allow a non-loopback --ui address (the page can command the session)");
  sub.add_option("--web", o.web_dir, "Directory of the built page (default <build>/web)");
  sub.add_option("--ui-client-queue", o.client_queue_bytes,
                 "Per-client send backlog of the live view before its frames are dropped, bytes")
      ->capture_default_str();
  return ui;
}

void finish_live_ui_options(const CLI::Option* ui, LiveUiOptions& o) {
  o.enabled = ui != nullptr && ui->count() > 0;
  if (o.listen.empty()) o.listen = "127.0.0.1:8765";  // a bare --ui
}

bool open_live_ui(const LiveUiOptions& options, const std::string& source_dir,
                  const std::string& name, std::unique_ptr<LiveUi>& out) {
  out.reset();
  if (!options.enabled) return true;
  try {
    out = std::make_unique<LiveUi>(options, source_dir, name);
  } catch (const std::invalid_argument& e) {  // non-loopback without --allow-remote, --web
    fmt::print(stderr, "{}: {}\n", name, e.what());
    return false;
  }
  return true;
}

void apply_adapter_command(const record::LiveCommand& cmd, follower::EndpointAdapter& adapter,
                           int64_t now_ns, LiveHandStats& stats) noexcept {
  switch (cmd.kind) {
    case record::LiveCommandKind::kEngage:
      ++stats.engage;
      if (adapter.state() == link::AdapterState::kDisabled) adapter.enable(now_ns);
      break;
    case record::LiveCommandKind::kDisable:
      ++stats.disable;
      adapter.disable();
      break;
    case record::LiveCommandKind::kEstop:
      ++stats.estop;
      adapter.estop();
      break;
    case record::LiveCommandKind::kScale:
      ++stats.scale;
      if (!adapter.set_scale(cmd.value)) ++stats.scale_refused;
      break;
    case record::LiveCommandKind::kRelease:
    case record::LiveCommandKind::kHand:
      break;
  }
}

fs::path default_ui_out_dir(const std::string& command) {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::array<char, 32> buf{};
  std::strftime(buf.data(), buf.size(), "%Y%m%dT%H%M%SZ", &tm);
  return fs::path("runs") / (std::string(buf.data()) + "-" + command);
}

fs::path default_web_dir() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  for (const fs::path& candidate :
       {exe.parent_path().parent_path() / "web", exe.parent_path() / "web"}) {
    if (fs::is_regular_file(candidate / "index.html", ec)) return candidate;
  }
  return {};
}

LiveUi::LiveUi(const LiveUiOptions& options, const std::string& source_dir, const std::string& name)
    : name_(name) {
  record::LiveServerConfig cfg;
  record::parse_listen_address(options.listen, cfg);
  cfg.allow_remote = options.allow_remote;
  cfg.static_dir = options.web_dir.empty() ? default_web_dir().string() : options.web_dir;
  cfg.models_dir = options.models_dir.empty() ? source_dir + "/models" : options.models_dir;
  cfg.name = name;
  cfg.client_queue_bytes = options.client_queue_bytes;
  if (!cfg.static_dir.empty() && !fs::is_regular_file(fs::path(cfg.static_dir) / "index.html")) {
    throw std::invalid_argument("--web " + cfg.static_dir + ": no index.html");
  }
  if (!cfg.allow_remote && !record::is_loopback_address(cfg.address)) {
    throw std::invalid_argument("--ui " + options.listen +
                                ": not a loopback address (add --allow-remote to permit it)");
  }
  record::SchemaCatalogue catalogue = record::SchemaCatalogue::standard();
  catalogue.load_directory("openmaster_msgs", fs::path(source_dir) / "msg" / "msg");
  server_ = std::make_unique<record::LiveServer>(std::move(catalogue), cfg);
  server_->set_client_message_handler([this](const record::LiveClientMessage& m) {
    const record::LiveCommandResult r = record::parse_live_command(m.topic, m.payload);
    if (!r.ok) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      server_->send_status(1, "refused " + std::string(m.topic) + ": " + r.error);
      return;
    }
    const uint32_t bit = 1U << static_cast<unsigned>(r.command.kind);
    if ((accepted_kinds_ & bit) == 0) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      server_->send_status(1, "refused " + std::string(record::live_command_name(r.command.kind)) +
                                  ": not applied by " + name_ + " (" + refuse_why_ + ")");
      return;
    }
    if (!commands_.try_push(r.command)) {
      ring_full_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    accepted_.fetch_add(1, std::memory_order_relaxed);
  });
}

LiveUi::~LiveUi() { stop(); }

void LiveUi::accept_only(std::initializer_list<record::LiveCommandKind> kinds, std::string why) {
  accepted_kinds_ = 0;
  for (const record::LiveCommandKind k : kinds) accepted_kinds_ |= 1U << static_cast<unsigned>(k);
  refuse_why_ = std::move(why);
}

void LiveUi::start() {
  server_->start();
  fmt::print("live view on {} (Foxglove WebSocket: foxglove.sdk.v1, foxglove.websocket.v1){}\n",
             url(), server_->config().static_dir.empty() ? " — page not built" : "");
  std::fflush(stdout);
}

void LiveUi::stop() {
  if (server_) server_->stop();
}

std::string LiveUi::url() const {
  const std::string& a = server_->config().address;
  const std::string host = a.find(':') != std::string::npos ? "[" + a + "]" : a;
  return fmt::format("http://{}:{}/", host, server_->port());
}

std::string LiveUi::summary_line() const {
  const record::LiveServerStats s = server_->stats();
  uint64_t client_drops = 0;
  for (const auto& c : s.clients) client_drops += c.frames_dropped;
  const LiveUiStats p = stats();
  return fmt::format(
      "live   {} messages streamed, {} dropped in the ring, {} connection(s), {} page commands "
      "({} refused, {} not polled), {} frames dropped for slow clients",
      s.published, s.dropped_producer, s.connections, p.commands, p.refused, p.ring_full,
      client_drops);
}

LiveUiStats LiveUi::stats() const {
  return {accepted_.load(std::memory_order_relaxed), refused_.load(std::memory_order_relaxed),
          ring_full_.load(std::memory_order_relaxed)};
}

}  // namespace openmaster::app
