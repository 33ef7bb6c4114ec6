#include "live/live_ui.hpp"

#include <fmt/core.h>

#include <cstdio>
#include <stdexcept>
#include <utility>

namespace openmaster::live {

namespace fs = std::filesystem;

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
  LiveServerConfig cfg;
  parse_listen_address(options.listen, cfg);
  cfg.allow_remote = options.allow_remote;
  cfg.static_dir = options.web_dir.empty() ? default_web_dir().string() : options.web_dir;
  cfg.models_dir = options.models_dir.empty() ? source_dir + "/models" : options.models_dir;
  cfg.name = name;
  cfg.client_queue_bytes = options.client_queue_bytes;
  if (!cfg.static_dir.empty() && !fs::is_regular_file(fs::path(cfg.static_dir) / "index.html")) {
    throw std::invalid_argument("--web " + cfg.static_dir + ": no index.html");
  }
  if (!cfg.allow_remote && !is_loopback_address(cfg.address)) {
    throw std::invalid_argument("--ui " + options.listen +
                                ": not a loopback address (add --allow-remote to permit it)");
  }
  record::SchemaCatalogue catalogue = record::SchemaCatalogue::standard();
  catalogue.load_directory("openmaster_msgs", fs::path(source_dir) / "msg" / "msg");
  server_ = std::make_unique<LiveServer>(std::move(catalogue), cfg);
  server_->set_client_message_handler([this](const LiveClientMessage& m) {
    const LiveCommandResult r = parse_live_command(m.topic, m.payload);
    if (!r.ok) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      server_->send_status(1, "refused " + std::string(m.topic) + ": " + r.error);
      return;
    }
    const uint32_t bit = 1U << static_cast<unsigned>(r.command.kind);
    if ((accepted_kinds_ & bit) == 0) {
      refused_.fetch_add(1, std::memory_order_relaxed);
      server_->send_status(1, "refused " + std::string(live_command_name(r.command.kind)) +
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

void LiveUi::accept_only(std::initializer_list<LiveCommandKind> kinds, std::string why) {
  accepted_kinds_ = 0;
  for (const LiveCommandKind k : kinds) accepted_kinds_ |= 1U << static_cast<unsigned>(k);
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
  const LiveServerStats s = server_->stats();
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

}  // namespace openmaster::live
