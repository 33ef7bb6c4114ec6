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
  cfg.read_only = options.read_only;
  cfg.rate_limit = options.rate_limit;
  cfg.allowed_origins = options.origins;
  cfg.allowed_hosts = options.hosts;
  cfg.tls_cert_file = options.tls_cert;
  cfg.tls_key_file = options.tls_key;
  if (!cfg.static_dir.empty() && !fs::is_regular_file(fs::path(cfg.static_dir) / "index.html")) {
    throw std::invalid_argument("--web " + cfg.static_dir + ": no index.html");
  }
  if (!cfg.allow_remote && !is_loopback_address(cfg.address)) {
    throw std::invalid_argument("--ui " + options.listen +
                                ": not a loopback address (add --allow-remote to permit it)");
  }
  if (cfg.allow_remote && (options.tls_cert.empty() || options.tls_key.empty())) {
    throw std::invalid_argument(
        "--allow-remote serves the console's command channel to other hosts: it needs TLS "
        "(--ui-cert CERT.pem --ui-key KEY.pem), else the session token and every command (engage, "
        "e-stop, scale) would cross the network in clear text, readable and forgeable");
  }
  if (!options.read_only) {
    token_ = options.token_file.empty() ? make_live_token() : read_token_file(options.token_file);
  } else if (!options.token_file.empty()) {
    throw std::invalid_argument(
        "--ui-token-file with --ui-readonly: a view-only session has no "
        "token");
  }
  cfg.token = token_;
  record::SchemaCatalogue catalogue = record::SchemaCatalogue::standard();
  catalogue.load_directory("openmaster_msgs", fs::path(source_dir) / "msg" / "msg");
  server_ = std::make_unique<LiveServer>(std::move(catalogue), cfg);
  // Server thread: token and rate were checked by the server; here the command itself.
  server_->set_command_handler([this](const LiveClientMessage& m) -> LiveVerdict {
    const LiveCommandResult r = parse_live_command(m.topic, m.payload);
    if (!r.ok) {
      return {LiveRefusal::kValidation, "refused " + std::string(m.topic) + ": " + r.error};
    }
    const uint32_t bit = 1U << static_cast<unsigned>(r.command.kind);
    if ((accepted_kinds_ & bit) == 0) {
      return {LiveRefusal::kNotApplied, "refused " +
                                            std::string(live_command_name(r.command.kind)) +
                                            ": not applied by " + name_ + " (" + refuse_why_ + ")"};
    }
    if (!commands_.try_push(r.command)) {
      return {LiveRefusal::kNotPolled, "refused " + std::string(live_command_name(r.command.kind)) +
                                           ": the session did not take the previous commands"};
    }
    return {};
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
  fmt::print("live view on {} ({}Foxglove WebSocket: foxglove.sdk.v1, foxglove.websocket.v1){}\n",
             page_url(),
             read_only()
                 ? "view only; "
                 : "commands need the token in the URL, e.g. Foxglove's ws(s)://…/?token=; ",
             server_->config().static_dir.empty() ? " — page not built" : "");
  std::fflush(stdout);
}

void LiveUi::stop() {
  if (server_) server_->stop();
}

std::string LiveUi::url() const {
  const std::string& a = server_->config().address;
  const std::string host = a.find(':') != std::string::npos ? "[" + a + "]" : a;
  return fmt::format("{}://{}:{}/", server_->tls() ? "https" : "http", host, server_->port());
}

std::string LiveUi::page_url() const {
  return token_ ? url() + "?token=" + token_hex(*token_) : url();
}

namespace {
constexpr LiveRefusal kCommandRefusals[] = {LiveRefusal::kToken, LiveRefusal::kReadOnly,
                                            LiveRefusal::kRate, LiveRefusal::kValidation,
                                            LiveRefusal::kNotApplied};
uint64_t refused_of(const LiveAccessStats& a, LiveRefusal r) {
  return a.refused[static_cast<std::size_t>(r)];
}
}  // namespace

std::string LiveUi::summary_line() const {
  const LiveServerStats s = server_->stats();
  uint64_t client_drops = 0;
  for (const auto& c : s.clients) client_drops += c.frames_dropped;
  const LiveUiStats p = stats();
  std::string reasons;
  for (std::size_t i = 1; i < kLiveRefusalCount; ++i) {
    if (s.access.refused[i] == 0) continue;
    reasons += fmt::format("{}{} {}", reasons.empty() ? ": " : ", ",
                           live_refusal_name(static_cast<LiveRefusal>(i)), s.access.refused[i]);
  }
  return fmt::format(
      "live   {} messages streamed, {} dropped in the ring, {} connection(s), {} page commands "
      "({} refused, {} not polled{}), {} frames dropped for slow clients",
      s.published, s.dropped_producer, s.connections, p.commands, p.refused, p.ring_full, reasons,
      client_drops);
}

LiveUiStats LiveUi::stats() const {
  const LiveAccessStats a = server_->stats().access;
  LiveUiStats s;
  s.commands = a.accepted;
  for (const LiveRefusal r : kCommandRefusals) s.refused += refused_of(a, r);
  s.ring_full = refused_of(a, LiveRefusal::kNotPolled);
  return s;
}

nlohmann::json LiveUi::access_json() const {
  const LiveServerStats s = server_->stats();
  nlohmann::json refused = nlohmann::json::object();
  for (std::size_t i = 1; i < kLiveRefusalCount; ++i) {
    refused[live_refusal_name(static_cast<LiveRefusal>(i))] = s.access.refused[i];
  }
  nlohmann::json clients = nlohmann::json::array();
  for (const auto& c : s.clients) {
    clients.push_back({{"id", c.client_id},
                       {"may_command", c.may_command},
                       {"commands", c.commands},
                       {"refused", c.commands_refused}});
  }
  const LiveServerConfig& cfg = server_->config();
  return {{"url", url()},
          {"tls", server_->tls()},
          {"read_only", read_only()},
          {"rate_limit_hz", cfg.rate_limit.rate_hz},
          {"rate_limit_burst", cfg.rate_limit.burst},
          {"accepted", s.access.accepted},
          {"refused", refused},
          {"records_dropped", s.access.records_dropped},
          {"peak_client_commands_per_s", s.access.peak_client_commands_per_s},
          {"clients", clients}};
}

}  // namespace openmaster::live
