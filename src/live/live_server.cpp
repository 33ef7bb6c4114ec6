// LiveServer: Foxglove WebSocket protocol and static HTTP over Boost.Beast (plain TCP, or TLS over
// OpenSSL), one server thread; the access gates of live_access.hpp at every request.

#include "live/live_server.hpp"

// GCC 12 reports -Wmaybe-uninitialized inside Boost.Beast's HTTP parser (boost::optional
// return in basic_parser::content_length) when inlined into this file; it is a known false
// positive of the library headers, not of this file.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <utility>  // before asio: it uses std::exchange

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <nlohmann/json.hpp>

#include <pthread.h>
#include <sched.h>

#include <charconv>
#include <chrono>
#include <deque>
#include <fstream>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace openmaster::live {

using record::RecordLane;
using record::RecordSlot;
using record::SchemaCatalogue;

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace ssl = asio::ssl;
using tcp = asio::ip::tcp;
using nlohmann::json;
using PlainStream = beast::tcp_stream;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;

namespace {

constexpr std::string_view kSubprotocolSdk = "foxglove.sdk.v1";
constexpr std::string_view kSubprotocolClassic = "foxglove.websocket.v1";
constexpr uint8_t kOpMessageData = 0x01;        // server → client
constexpr uint8_t kOpClientMessageData = 0x01;  // client → server
constexpr std::size_t kMaxDrainPerTick = 1u << 16;
constexpr std::size_t kMaxClientMessageBytes = 64u << 10;  // larger client frames close the socket
constexpr std::size_t kMaxRecordDetail = 160;              // characters of detail in a record
constexpr int64_t kRateStatusPeriodNs = 1'000'000'000;     // at most one rate status per second

int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string clip(std::string_view s, std::size_t n = kMaxRecordDetail) {
  return std::string(s.substr(0, n));
}

constexpr std::string_view kRecordSchema =
    R"schema({"type":"object","title":"openmaster/LiveCommandRecord","description":"One command of the live view (accepted or refused) or one refused connection","properties":{"client":{"type":"integer","description":"client id (0: refused before it was a client)"},"remote":{"type":"string","description":"peer address:port"},"event":{"type":"string","enum":["command","upgrade","http"]},"topic":{"type":"string"},"cmd":{"type":"string"},"side":{"type":"string"},"accepted":{"type":"boolean"},"reason":{"type":"string","enum":["accepted","origin","host","token","read_only","rate","validation","not_applied","not_polled"]},"detail":{"type":"string"}},"required":["client","event","accepted","reason"]})schema";

struct Channel {
  uint16_t id = 0;
  std::string topic, encoding, schema_name, schema_encoding, schema;
};

json channel_json(const Channel& c) {
  return json{{"id", c.id},
              {"topic", c.topic},
              {"encoding", c.encoding},
              {"schemaName", c.schema_name},
              {"schema", c.schema},
              {"schemaEncoding", c.schema_encoding}};
}

std::string content_type(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".urdf" || ext == ".xml") return "application/xml";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".ico") return "image/x-icon";
  return "application/octet-stream";
}

// The supported subprotocol the client offered first ("" when none).
std::string pick_subprotocol(std::string_view offered) {
  while (!offered.empty()) {
    const auto comma = offered.find(',');
    std::string_view tok = offered.substr(0, comma);
    while (!tok.empty() && (tok.front() == ' ' || tok.front() == '\t')) tok.remove_prefix(1);
    while (!tok.empty() && (tok.back() == ' ' || tok.back() == '\t')) tok.remove_suffix(1);
    if (tok == kSubprotocolSdk || tok == kSubprotocolClassic) return std::string(tok);
    if (comma == std::string_view::npos) break;
    offered.remove_prefix(comma + 1);
  }
  return "";
}

}  // namespace

// A connected WebSocket client, whatever its transport (plain or TLS).
class WsClient {
 public:
  virtual ~WsClient() = default;
  virtual void deliver(uint16_t channel, int64_t log_time_ns, std::span<const uint8_t> payload) = 0;
  virtual void send_json(const std::string& text) = 0;
  virtual void close() = 0;
  [[nodiscard]] virtual LiveClientStats stats() const = 0;
};

struct LiveServer::Impl {
  Impl(SchemaCatalogue cat, LiveServerConfig cfg)
      : catalogue(std::move(cat)), config(std::move(cfg)), timer(io) {}

  uint16_t add_channel(Channel c);
  void start();
  void stop();
  void accept();
  void drain_tick();
  void drain();
  void remove(const WsClient* s);
  void broadcast_json(const std::string& text);
  // Counts one command verdict or refused connection and writes its record (server thread).
  void account(uint32_t client, const std::string& remote, std::string_view event,
               std::string_view topic, std::span<const uint8_t> payload, LiveRefusal reason,
               std::string_view detail);

  SchemaCatalogue catalogue;
  LiveServerConfig config;
  asio::io_context io;
  std::optional<tcp::acceptor> acceptor;
  asio::steady_timer timer;
  std::thread thread;

  mutable std::mutex mutex;  // channels, lanes, sessions (never taken by producers)
  std::vector<Channel> channels;
  std::vector<std::unique_ptr<RecordLane>> lanes;
  std::vector<std::shared_ptr<WsClient>> sessions;
  CommandHandler handler;
  RecordSlot slot;
  std::optional<ssl::context> tls;  // set in start() when a certificate is configured
  LiveHostPolicy policy;            // set in start() (the bound port)
  RecordLane* record_lane = nullptr;
  uint16_t record_channel = 0;
  std::atomic<int64_t> last_log_ns{0};  // newest log time drained: the session's clock

  std::atomic<uint64_t> drained{0}, client_messages{0}, connections{0}, http_requests{0};
  std::atomic<uint64_t> accepted{0}, records_dropped{0};
  std::atomic<uint32_t> peak_rate{0};  // most publications of one client in one second
  std::array<std::atomic<uint64_t>, kLiveRefusalCount> refused{};
  uint32_t next_client_id = 1;
  std::atomic<uint16_t> bound_port{0};
  std::atomic<bool> running{false};
  bool stopped = false;
  int64_t session_start_ns = 0;
};

// One WebSocket client. Lives on the server thread only (except the atomic counters).
template <class Stream>
class WsSession : public WsClient, public std::enable_shared_from_this<WsSession<Stream>> {
 public:
  WsSession(Stream stream, LiveServer::Impl& server, uint32_t id, std::string subprotocol,
            std::string remote, bool may_command)
      : ws_(std::move(stream)),
        server_(server),
        id_(id),
        subprotocol_(std::move(subprotocol)),
        remote_(std::move(remote)),
        may_command_(may_command),
        bucket_(server.config.rate_limit) {}

  void run(http::request<http::string_body> req) {
    ws_.read_message_max(kMaxClientMessageBytes);
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(
        websocket::stream_base::decorator([proto = subprotocol_](websocket::response_type& res) {
          res.set(http::field::sec_websocket_protocol, proto);
          res.set(http::field::server, "openmaster");
        }));
    ws_.async_accept(req, [self = this->shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->on_accept();
    });
  }

  // A message data frame for every subscription of this client on `channel`.
  void deliver(uint16_t channel, int64_t log_time_ns, std::span<const uint8_t> payload) override {
    for (const auto& [sub_id, ch] : subscriptions_) {
      if (ch != channel) continue;
      const std::size_t size = 1 + 4 + 8 + payload.size();
      if (queued_bytes_ + size > server_.config.client_queue_bytes) {
        frames_dropped_.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      auto frame = std::make_shared<std::string>(size, '\0');
      char* p = frame->data();
      p[0] = static_cast<char>(kOpMessageData);
      const uint32_t sid = sub_id;
      const auto t = static_cast<uint64_t>(log_time_ns);
      for (int i = 0; i < 4; ++i) p[1 + i] = static_cast<char>((sid >> (8 * i)) & 0xff);
      for (int i = 0; i < 8; ++i) p[5 + i] = static_cast<char>((t >> (8 * i)) & 0xff);
      if (!payload.empty()) std::memcpy(p + 13, payload.data(), payload.size());
      frames_sent_.fetch_add(1, std::memory_order_relaxed);
      enqueue(std::move(frame), false);
    }
  }

  void send_json(const std::string& text) override {
    enqueue(std::make_shared<std::string>(text), true);
  }

  void close() override {
    closed_ = true;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

  [[nodiscard]] LiveClientStats stats() const override {
    LiveClientStats s;
    s.client_id = id_;
    s.subprotocol = subprotocol_;
    s.remote = remote_;
    s.may_command = may_command_;
    s.commands = commands_.load(std::memory_order_relaxed);
    s.commands_refused = commands_refused_.load(std::memory_order_relaxed);
    s.frames_sent = frames_sent_.load(std::memory_order_relaxed);
    s.frames_dropped = frames_dropped_.load(std::memory_order_relaxed);
    s.queued_bytes = queued_bytes_atomic_.load(std::memory_order_relaxed);
    s.subscriptions = subscriptions_count_.load(std::memory_order_relaxed);
    return s;
  }

 private:
  struct Out {
    std::shared_ptr<const std::string> data;
    bool text = false;
  };
  struct ClientChannel {
    std::string topic, encoding, schema_name;
  };

  void on_accept() {
    server_.connections.fetch_add(1, std::memory_order_relaxed);
    {
      std::lock_guard lock(server_.mutex);
      server_.sessions.push_back(this->shared_from_this());
      // clientPublish (and the encodings it needs) only for a client that may command.
      json info{{"op", "serverInfo"},
                {"name", server_.config.name},
                {"capabilities", may_command_ ? json::array({"clientPublish"}) : json::array()},
                {"metadata", json::object({{"subprotocol", subprotocol_},
                                           {"access", may_command_ ? "command" : "view"}})},
                {"sessionId", std::to_string(server_.session_start_ns)}};
      if (may_command_) info["supportedEncodings"] = json::array({"json", "cdr"});
      send_json(info.dump());
      json adv{{"op", "advertise"}, {"channels", json::array()}};
      for (const auto& c : server_.channels) adv["channels"].push_back(channel_json(c));
      send_json(adv.dump());
    }
    do_read();
  }

  void do_read() {
    ws_.async_read(rbuf_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->fail();
        return;
      }
      const auto data = self->rbuf_.cdata();
      const std::span<const uint8_t> bytes(static_cast<const uint8_t*>(data.data()), data.size());
      if (self->ws_.got_text()) {
        self->on_text(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
      } else {
        self->on_binary(bytes);
      }
      self->rbuf_.consume(self->rbuf_.size());
      self->do_read();
    });
  }

  void status(int level, const std::string& message) {
    send_json(json{{"op", "status"}, {"level", level}, {"message", message}}.dump());
  }

  void on_text(std::string_view text) {
    const json msg = json::parse(text, nullptr, false);
    if (msg.is_discarded() || !msg.is_object() || !msg.contains("op") || !msg["op"].is_string()) {
      status(2, "live server: expected a JSON object with an \"op\" string");
      return;
    }
    const std::string op = msg["op"].get<std::string>();
    try {
      if (op == "subscribe") {
        for (const auto& s : msg.at("subscriptions")) {
          const auto sub_id = s.at("id").get<uint32_t>();
          const auto channel = s.at("channelId").get<uint32_t>();
          std::size_t n_channels = 0;
          {
            std::lock_guard lock(server_.mutex);
            n_channels = server_.channels.size();
          }
          if (channel == 0 || channel > n_channels) {
            status(1, "live server: subscribe to unknown channel " + std::to_string(channel));
            continue;
          }
          subscriptions_[sub_id] = static_cast<uint16_t>(channel);
        }
      } else if (op == "unsubscribe") {
        for (const auto& id : msg.at("subscriptionIds")) subscriptions_.erase(id.get<uint32_t>());
      } else if (op == "advertise") {
        for (const auto& c : msg.at("channels")) {
          ClientChannel cc;
          cc.topic = c.at("topic").get<std::string>();
          cc.encoding = c.at("encoding").get<std::string>();
          cc.schema_name = c.value("schemaName", std::string());
          if (cc.encoding != "json" && cc.encoding != "cdr") {
            status(1, "live server: client channel " + cc.topic + " has encoding '" + cc.encoding +
                          "', expected json or cdr");
            continue;
          }
          client_channels_[c.at("id").get<uint32_t>()] = std::move(cc);
        }
      } else if (op == "unadvertise") {
        for (const auto& id : msg.at("channelIds")) client_channels_.erase(id.get<uint32_t>());
      } else {
        status(1, "live server: unsupported op '" + op + "'");
      }
    } catch (const json::exception& e) {
      status(2, "live server: malformed '" + op + "': " + e.what());
    }
    subscriptions_count_.store(static_cast<uint32_t>(subscriptions_.size()),
                               std::memory_order_relaxed);
  }

  void on_binary(std::span<const uint8_t> bytes) {
    if (bytes.size() < 5 || bytes[0] != kOpClientMessageData) {
      status(2, "live server: expected a client message data frame (op 0x01, u32 channel id)");
      return;
    }
    uint32_t channel = 0;
    for (int i = 0; i < 4; ++i) channel |= static_cast<uint32_t>(bytes[1 + i]) << (8 * i);
    const auto payload = bytes.subspan(5);
    const int64_t now = steady_ns();
    count_rate(now);
    const auto it = client_channels_.find(channel);
    if (it == client_channels_.end()) {
      const std::string why = "message on unadvertised client channel " + std::to_string(channel);
      refuse("", payload, LiveRefusal::kValidation, why, "live server: " + why);
      return;
    }
    const std::string& topic = it->second.topic;
    // Gate 3: the token (or a view-only session).
    if (!may_command_) {
      const bool ro = server_.config.read_only;
      refuse(topic, payload, ro ? LiveRefusal::kReadOnly : LiveRefusal::kToken,
             ro ? "view-only session" : "no valid session token",
             "refused " + topic +
                 (ro ? ": this session is view only (replay or --ui-readonly)"
                     : ": this client has no valid session token (view only); open the URL "
                       "the session printed (…/?token=…)"));
      return;
    }
    if (!bucket_.take(now)) {
      const bool tell = now - last_rate_status_ns_ >= kRateStatusPeriodNs;
      if (tell) last_rate_status_ns_ = now;
      refuse(topic, payload, LiveRefusal::kRate, "above the command rate limit",
             tell ? "refused " + topic + ": above " +
                        std::to_string(static_cast<int>(server_.config.rate_limit.rate_hz)) +
                        " commands/s for this client"
                  : std::string());
      return;
    }
    server_.client_messages.fetch_add(1, std::memory_order_relaxed);
    LiveVerdict verdict;
    if (server_.handler) {
      LiveClientMessage m;
      m.client_id = id_;
      m.topic = topic;
      m.encoding = it->second.encoding;
      m.schema_name = it->second.schema_name;
      m.payload = payload;
      try {
        verdict = server_.handler(m);
      } catch (const std::exception& e) {
        verdict = {LiveRefusal::kValidation,
                   std::string("live server: client message handler failed: ") + e.what()};
      }
    }
    if (verdict.reason != LiveRefusal::kNone) {
      refuse(topic, payload, verdict.reason, verdict.message, verdict.message);
      return;
    }
    commands_.fetch_add(1, std::memory_order_relaxed);
    server_.account(id_, remote_, "command", topic, payload, LiveRefusal::kNone, "");
  }

  // Publications per whole second of the steady clock; the highest count so far, per client and
  // over the server (the measure the rate limit is set against).
  void count_rate(int64_t now) {
    const int64_t second = now / 1'000'000'000;
    if (second != rate_second_) {
      rate_second_ = second;
      rate_count_ = 0;
    }
    ++rate_count_;
    if (rate_count_ > server_.peak_rate.load(std::memory_order_relaxed)) {
      server_.peak_rate.store(rate_count_, std::memory_order_relaxed);
    }
  }

  // Counts and records a refused publication; tells the client (when `status_text` is set).
  void refuse(std::string_view topic, std::span<const uint8_t> payload, LiveRefusal reason,
              std::string_view detail, const std::string& status_text) {
    commands_refused_.fetch_add(1, std::memory_order_relaxed);
    server_.account(id_, remote_, "command", topic, payload, reason, detail);
    // (Not when the client does not read: a flood of refusals must not grow its backlog.)
    if (!status_text.empty() && queued_bytes_ < server_.config.client_queue_bytes) {
      status(1, status_text);
    }
  }

  void enqueue(std::shared_ptr<const std::string> data, bool text) {
    if (closed_) return;
    queued_bytes_ += data->size();
    queued_bytes_atomic_.store(queued_bytes_, std::memory_order_relaxed);
    queue_.push_back(Out{std::move(data), text});
    if (!writing_) do_write();
  }

  void do_write() {
    writing_ = true;
    ws_.text(queue_.front().text);
    ws_.async_write(asio::buffer(*queue_.front().data), [self = this->shared_from_this()](
                                                            beast::error_code ec, std::size_t) {
      if (ec) {
        self->fail();
        return;
      }
      self->queued_bytes_ -= self->queue_.front().data->size();
      self->queued_bytes_atomic_.store(self->queued_bytes_, std::memory_order_relaxed);
      self->queue_.pop_front();
      if (self->queue_.empty()) {
        self->writing_ = false;
      } else {
        self->do_write();
      }
    });
  }

  void fail() {
    if (closed_) return;
    close();
    queue_.clear();
    server_.remove(this);
  }

  websocket::stream<Stream> ws_;
  LiveServer::Impl& server_;
  uint32_t id_;
  std::string subprotocol_;
  std::string remote_;
  bool may_command_;
  LiveTokenBucket bucket_;
  int64_t last_rate_status_ns_ = INT64_MIN / 2;
  int64_t rate_second_ = -1;
  uint32_t rate_count_ = 0;
  beast::flat_buffer rbuf_;
  std::deque<Out> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool closed_ = false;
  std::map<uint32_t, uint16_t> subscriptions_;  // subscription id → channel id
  std::map<uint32_t, ClientChannel> client_channels_;
  std::atomic<uint64_t> frames_sent_{0}, frames_dropped_{0}, queued_bytes_atomic_{0};
  std::atomic<uint64_t> commands_{0}, commands_refused_{0};
  std::atomic<uint32_t> subscriptions_count_{0};
};

// One HTTP connection (plain or TLS): serves files, or hands an upgrade over to a WsSession,
// after the Host and Origin gates.
template <class Stream>
class HttpSession : public std::enable_shared_from_this<HttpSession<Stream>> {
 public:
  HttpSession(Stream stream, LiveServer::Impl& server)
      : stream_(std::move(stream)), server_(server) {}

  void run() { do_read(); }

 private:
  void do_read() {
    req_ = {};
    beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buf_, req_,
                     [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                       if (ec) return;
                       self->on_request();
                     });
  }

  std::string remote() {
    beast::error_code ec;
    const auto ep = beast::get_lowest_layer(stream_).socket().remote_endpoint(ec);
    return ec ? "?" : ep.address().to_string() + ":" + std::to_string(ep.port());
  }

  void on_request() {
    const bool upgrade = websocket::is_upgrade(req_);
    const std::string_view event = upgrade ? "upgrade" : "http";
    // Gate 1: Host (DNS rebinding), for the page's requests and the upgrade alike.
    const auto host = req_[http::field::host];
    if (!host_allowed(std::string_view(host.data(), host.size()), server_.policy)) {
      server_.account(0, remote(), event, "", {}, LiveRefusal::kHost,
                      "Host '" + clip(std::string_view(host.data(), host.size()), 80) + "'");
      respond(http::status::forbidden,
              "refused: the Host header does not name this server (its address, localhost, or "
              "a name given with --ui-host)\n",
              "text/plain", false);
      return;
    }
    if (upgrade) {
      // Gate 2: Origin (cross-site WebSocket hijacking). No Origin: a native client.
      if (req_.find(http::field::origin) != req_.end()) {
        const auto origin = req_[http::field::origin];
        const std::string_view o(origin.data(), origin.size());
        if (!origin_allowed(o, server_.policy)) {
          server_.account(0, remote(), event, "", {}, LiveRefusal::kOrigin,
                          "Origin '" + clip(o, 80) + "'");
          respond(http::status::forbidden,
                  "refused: a WebSocket from this Origin is not accepted (only the page's own "
                  "origin and those given with --ui-origin)\n",
                  "text/plain", false);
          return;
        }
      }
      const auto offered = req_[http::field::sec_websocket_protocol];
      const std::string proto = pick_subprotocol(std::string_view(offered.data(), offered.size()));
      if (proto.empty()) {
        respond(http::status::bad_request,
                "expected Sec-WebSocket-Protocol foxglove.sdk.v1 or foxglove.websocket.v1\n",
                "text/plain", false);
        return;
      }
      // Gate 3: the token decides whether this client may command (it may view either way).
      bool may_command = false;
      if (server_.config.token && !server_.config.read_only) {
        const auto given =
            query_parameter(std::string_view(req_.target().data(), req_.target().size()), "token");
        const auto parsed = given ? parse_token_hex(*given) : std::nullopt;
        may_command = parsed && tokens_equal(*parsed, *server_.config.token);
      }
      beast::get_lowest_layer(stream_).expires_never();
      const uint32_t id = server_.next_client_id++;
      std::string peer = remote();
      std::make_shared<WsSession<Stream>>(std::move(stream_), server_, id, proto, std::move(peer),
                                          may_command)
          ->run(std::move(req_));
      return;
    }
    server_.http_requests.fetch_add(1, std::memory_order_relaxed);
    if (req_.method() != http::verb::get && req_.method() != http::verb::head) {
      respond(http::status::method_not_allowed, "GET only\n", "text/plain", req_.keep_alive());
      return;
    }
    std::string target(req_.target().data(), req_.target().size());
    if (const auto q = target.find('?'); q != std::string::npos) target.resize(q);
    if (target.empty() || target.front() != '/' || target.find("..") != std::string::npos ||
        target.find('\\') != std::string::npos || target.find('%') != std::string::npos) {
      respond(http::status::bad_request, "bad path\n", "text/plain", false);
      return;
    }
    std::filesystem::path file;
    constexpr std::string_view kModels = "/models/";
    if (target.rfind(kModels, 0) == 0) {
      if (server_.config.models_dir.empty()) {
        respond(http::status::not_found, "no models directory configured\n", "text/plain",
                req_.keep_alive());
        return;
      }
      file = std::filesystem::path(server_.config.models_dir) / target.substr(kModels.size());
    } else {
      if (server_.config.static_dir.empty()) {
        respond(http::status::not_found,
                "OpenMaster live server: no page configured (static_dir); Foxglove clients "
                "connect to this address with WebSocket\n",
                "text/plain", req_.keep_alive());
        return;
      }
      if (target == "/") target = "/index.html";
      file = std::filesystem::path(server_.config.static_dir) / target.substr(1);
    }
    std::error_code fec;
    if (!std::filesystem::is_regular_file(file, fec)) {
      respond(http::status::not_found, "not found: " + target + "\n", "text/plain",
              req_.keep_alive());
      return;
    }
    std::ifstream in(file, std::ios::binary);
    std::ostringstream body;
    body << in.rdbuf();
    respond(http::status::ok, body.str(), content_type(file), req_.keep_alive());
  }

  void respond(http::status status, std::string body, const std::string& type, bool keep_alive) {
    auto res = std::make_shared<http::response<http::string_body>>(status, req_.version());
    res->set(http::field::server, "openmaster");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-cache");
    // The page's URL carries the session token: never hand it to anyone in a Referer.
    res->set("Referrer-Policy", "no-referrer");
    res->set("X-Content-Type-Options", "nosniff");
    res->keep_alive(keep_alive);
    const bool head = req_.method() == http::verb::head;
    res->body() = std::move(body);
    res->prepare_payload();
    if (head) res->body().clear();
    http::async_write(
        stream_, *res,
        [self = this->shared_from_this(), res, keep_alive](beast::error_code ec, std::size_t) {
          if (ec) return;
          if (keep_alive) {
            self->do_read();
          } else {
            beast::error_code e;
            beast::get_lowest_layer(self->stream_).socket().shutdown(tcp::socket::shutdown_send, e);
          }
        });
  }

  Stream stream_;
  LiveServer::Impl& server_;
  beast::flat_buffer buf_;
  http::request<http::string_body> req_;
};

// ---------------------------------------------------------------------------------------------

uint16_t LiveServer::Impl::add_channel(Channel c) {
  std::lock_guard lock(mutex);
  if (channels.size() >= 0xffff) throw std::length_error("live server: too many channels");
  c.id = static_cast<uint16_t>(channels.size() + 1);
  channels.push_back(c);
  if (running.load()) {
    asio::post(io, [this, c] {
      json adv{{"op", "advertise"}, {"channels", json::array({channel_json(c)})}};
      broadcast_json(adv.dump());
    });
  }
  return c.id;
}

void LiveServer::Impl::broadcast_json(const std::string& text) {
  std::lock_guard lock(mutex);
  for (const auto& s : sessions) s->send_json(text);
}

void LiveServer::Impl::remove(const WsClient* s) {
  std::lock_guard lock(mutex);
  std::erase_if(sessions, [s](const std::shared_ptr<WsClient>& p) { return p.get() == s; });
}

void LiveServer::Impl::account(uint32_t client, const std::string& remote, std::string_view event,
                               std::string_view topic, std::span<const uint8_t> payload,
                               LiveRefusal reason, std::string_view detail) {
  if (reason == LiveRefusal::kNone) {
    accepted.fetch_add(1, std::memory_order_relaxed);
  } else {
    refused[static_cast<std::size_t>(reason)].fetch_add(1, std::memory_order_relaxed);
  }
  if (record_lane == nullptr) return;
  json rec{{"client", client},
           {"remote", remote},
           {"event", event},
           {"accepted", reason == LiveRefusal::kNone},
           {"reason", live_refusal_name(reason)}};
  if (!topic.empty()) rec["topic"] = clip(topic, 64);
  // The command's name and side, as the client wrote them (whatever the verdict).
  if (!payload.empty()) {
    const json p = json::parse(payload.begin(), payload.end(), nullptr, false);
    if (p.is_object()) {
      for (const char* key : {"cmd", "side"}) {
        if (p.contains(key) && p[key].is_string()) rec[key] = clip(p[key].get<std::string>(), 32);
      }
    }
  }
  if (!detail.empty()) rec["detail"] = clip(detail);
  const std::string text = rec.dump(-1, ' ', false, json::error_handler_t::replace);
  const int64_t t = last_log_ns.load(std::memory_order_relaxed);
  if (!record_lane->push(record_channel, 0, t, t,
                         std::span(reinterpret_cast<const uint8_t*>(text.data()), text.size()))) {
    records_dropped.fetch_add(1, std::memory_order_relaxed);
  }
}

void LiveServer::Impl::start() {
  if (running.load() || stopped) {
    if (stopped) throw std::logic_error("live server: a stopped server cannot be restarted");
    return;
  }
  const bool loopback = is_loopback_address(config.address);
  if (!loopback && !config.allow_remote) {
    throw std::invalid_argument("live server: refusing to bind " + config.address + ":" +
                                std::to_string(config.port) +
                                ": not a loopback address (the live view and its controls "
                                "reach the console); set allow_remote to serve other hosts");
  }
  const bool want_tls = !config.tls_cert_file.empty() || !config.tls_key_file.empty();
  if (config.allow_remote && !want_tls) {
    throw std::invalid_argument(
        "live server: refusing to serve " + config.address + ":" + std::to_string(config.port) +
        " to other hosts in clear text: the page's session token and every command (engage, "
        "e-stop, scale) would cross the network readable and forgeable by anyone on it; give a "
        "TLS certificate and key (--ui-cert, --ui-key, PEM) with --allow-remote");
  }
  if (want_tls) {
    if (config.tls_cert_file.empty() || config.tls_key_file.empty()) {
      throw std::invalid_argument(
          "live server: TLS needs both a certificate and a key (--ui-cert and --ui-key)");
    }
    ssl::context ctx(ssl::context::tls_server);
    ctx.set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                    ssl::context::no_sslv3 | ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1);
    beast::error_code tec;
    ctx.use_certificate_chain_file(config.tls_cert_file, tec);
    if (tec) {
      throw std::invalid_argument("live server: --ui-cert " + config.tls_cert_file +
                                  ": not a readable PEM certificate (" + tec.message() + ")");
    }
    ctx.use_private_key_file(config.tls_key_file, ssl::context::pem, tec);
    if (tec) {
      throw std::invalid_argument("live server: --ui-key " + config.tls_key_file +
                                  ": not a readable PEM private key (" + tec.message() + ")");
    }
    if (SSL_CTX_check_private_key(ctx.native_handle()) != 1) {
      throw std::invalid_argument("live server: --ui-key " + config.tls_key_file +
                                  " does not belong to the certificate " + config.tls_cert_file);
    }
    tls.emplace(std::move(ctx));
  }
  const std::string addr = config.address == "localhost" ? "127.0.0.1" : config.address;
  const tcp::endpoint ep(asio::ip::make_address(addr), config.port);
  tcp::acceptor a(io);
  beast::error_code ec;
  a.open(ep.protocol(), ec);
  if (!ec) a.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) a.bind(ep, ec);
  if (!ec) a.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    throw std::runtime_error("live server: cannot listen on " + addr + ":" +
                             std::to_string(config.port) + ": " + ec.message());
  }
  bound_port.store(a.local_endpoint().port());
  acceptor.emplace(std::move(a));
  policy.bound_address = config.address;
  policy.port = bound_port.load();
  policy.tls = tls.has_value();
  policy.names = config.allowed_hosts;
  policy.origins = config.allowed_origins;
  session_start_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
  running.store(true);
  accept();
  drain_tick();
  thread = std::thread([this] {
    // Time-shared whatever the creator's policy: a session that put its control thread on
    // SCHED_FIFO before starting the live view must not have the view compete with its loops.
    sched_param sp{};
    sp.sched_priority = 0;
    (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    io.run();
  });
}

void LiveServer::Impl::accept() {
  acceptor->async_accept(asio::make_strand(io), [this](beast::error_code ec, tcp::socket s) {
    if (ec) {
      if (ec == asio::error::operation_aborted || !acceptor->is_open()) return;
    } else if (!tls) {
      std::make_shared<HttpSession<PlainStream>>(PlainStream(std::move(s)), *this)->run();
    } else {
      auto stream = std::make_shared<TlsStream>(std::move(s), *tls);
      beast::get_lowest_layer(*stream).expires_after(std::chrono::seconds(10));
      stream->async_handshake(ssl::stream_base::server, [this, stream](beast::error_code hec) {
        if (hec) return;  // not TLS, or a failed handshake: nothing was exchanged
        std::make_shared<HttpSession<TlsStream>>(std::move(*stream), *this)->run();
      });
    }
    accept();
  });
}

void LiveServer::Impl::drain_tick() {
  timer.expires_after(std::chrono::nanoseconds(std::max<int64_t>(config.drain_period_ns, 100'000)));
  timer.async_wait([this](beast::error_code ec) {
    if (ec) return;
    drain();
    drain_tick();
  });
}

void LiveServer::Impl::drain() {
  std::lock_guard lock(mutex);
  std::size_t n = 0;
  for (auto& lane : lanes) {
    while (n < kMaxDrainPerTick && lane->pop(slot)) {
      ++n;
      const std::span<const uint8_t> payload(slot.bytes.data(), slot.size);
      for (const auto& s : sessions) s->deliver(slot.channel_id, slot.log_time_ns, payload);
      if (slot.log_time_ns > last_log_ns.load(std::memory_order_relaxed)) {
        last_log_ns.store(slot.log_time_ns, std::memory_order_relaxed);
      }
    }
  }
  drained.fetch_add(n, std::memory_order_relaxed);
}

void LiveServer::Impl::stop() {
  if (!running.load()) {
    stopped = true;
    return;
  }
  std::promise<void> done;
  asio::post(io, [this, &done] {
    beast::error_code ec;
    acceptor->close(ec);
    timer.cancel();
    std::vector<std::shared_ptr<WsClient>> all;
    {
      std::lock_guard lock(mutex);
      all = sessions;
    }
    for (const auto& s : all) s->close();
    done.set_value();
  });
  done.get_future().wait();
  io.stop();
  if (thread.joinable()) thread.join();
  {
    std::lock_guard lock(mutex);
    sessions.clear();
  }
  running.store(false);
  stopped = true;
}

// ---------------------------------------------------------------------------------------------

LiveServer::LiveServer(SchemaCatalogue catalogue, LiveServerConfig config)
    : impl_(std::make_unique<Impl>(std::move(catalogue), std::move(config))) {
  default_lane_ = &add_lane();
}

LiveServer::~LiveServer() {
  try {
    stop();
  } catch (...) {  // NOLINT(bugprone-empty-catch): nothing to report from a destructor
  }
}

uint16_t LiveServer::add_ros2_channel(std::string_view topic, std::string_view type) {
  Channel c;
  c.topic = topic;
  c.encoding = "cdr";
  c.schema_name = SchemaCatalogue::normalise(type);
  c.schema_encoding = "ros2msg";
  c.schema = impl_->catalogue.ros2msg_schema(c.schema_name);
  return impl_->add_channel(std::move(c));
}

uint16_t LiveServer::add_channel(std::string_view topic, std::string_view encoding,
                                 std::string_view schema_name, std::string_view schema_encoding,
                                 std::string_view schema) {
  Channel c;
  c.topic = topic;
  c.encoding = encoding;
  c.schema_name = schema_name;
  c.schema_encoding = schema_encoding;
  c.schema = schema;
  return impl_->add_channel(std::move(c));
}

RecordLane& LiveServer::add_lane() {
  std::lock_guard lock(impl_->mutex);
  impl_->lanes.push_back(std::make_unique<RecordLane>());
  return *impl_->lanes.back();
}

void LiveServer::set_command_handler(CommandHandler handler) {
  std::lock_guard lock(impl_->mutex);
  impl_->handler = std::move(handler);
}

void LiveServer::set_client_message_handler(ClientMessageHandler handler) {
  set_command_handler([h = std::move(handler)](const LiveClientMessage& m) {
    h(m);
    return LiveVerdict{};
  });
}

void LiveServer::set_record_sink(RecordLane& lane, uint16_t channel_id) {
  std::lock_guard lock(impl_->mutex);
  impl_->record_lane = &lane;
  impl_->record_channel = channel_id;
}

std::string_view live_command_record_schema() { return kRecordSchema; }

void LiveServer::start() { impl_->start(); }
void LiveServer::stop() { impl_->stop(); }
bool LiveServer::running() const noexcept { return impl_->running.load(); }
uint16_t LiveServer::port() const noexcept { return impl_->bound_port.load(); }
bool LiveServer::tls() const noexcept { return impl_->tls.has_value(); }
const LiveServerConfig& LiveServer::config() const noexcept { return impl_->config; }

LiveServerStats LiveServer::stats() const {
  LiveServerStats s;
  std::lock_guard lock(impl_->mutex);
  for (const auto& l : impl_->lanes) {
    s.published += l->pushed();
    s.dropped_producer += l->dropped_full() + l->dropped_oversize();
  }
  s.drained = impl_->drained.load();
  s.client_messages = impl_->client_messages.load();
  s.connections = impl_->connections.load();
  s.http_requests = impl_->http_requests.load();
  s.access.accepted = impl_->accepted.load();
  for (std::size_t i = 0; i < kLiveRefusalCount; ++i)
    s.access.refused[i] = impl_->refused[i].load();
  s.access.records_dropped = impl_->records_dropped.load();
  s.access.peak_client_commands_per_s = impl_->peak_rate.load();
  for (const auto& c : impl_->sessions) s.clients.push_back(c->stats());
  return s;
}

void LiveServer::send_status(int level, std::string_view message) {
  if (!impl_->running.load()) return;
  asio::post(impl_->io, [this, level, m = std::string(message)] {
    impl_->broadcast_json(json{{"op", "status"}, {"level", level}, {"message", m}}.dump());
  });
}

// ---------------------------------------------------------------------------------------------

bool is_loopback_address(std::string_view address) {
  if (address == "localhost") return true;
  beast::error_code ec;
  const auto a = asio::ip::make_address(std::string(address), ec);
  if (ec) {
    throw std::invalid_argument("live server: '" + std::string(address) +
                                "' is not an IP address (expected e.g. 127.0.0.1, ::1 or "
                                "localhost)");
  }
  return a.is_loopback();
}

namespace {
uint16_t parse_port(std::string_view text, std::string_view whole) {
  unsigned value = 0;
  const auto* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, value);
  if (text.empty() || r.ec != std::errc() || r.ptr != end || value > 65535) {
    throw std::invalid_argument("live server: bad port '" + std::string(text) + "' in '" +
                                std::string(whole) + "' (expected ADDR:PORT, PORT 0..65535)");
  }
  return static_cast<uint16_t>(value);
}
bool all_digits(std::string_view s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string_view::npos;
}
}  // namespace

void parse_listen_address(std::string_view text, LiveServerConfig& config) {
  if (text.empty()) return;
  if (text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string_view::npos) {
      throw std::invalid_argument("live server: unterminated '[' in '" + std::string(text) + "'");
    }
    config.address = std::string(text.substr(1, close - 1));
    const auto rest = text.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') {
        throw std::invalid_argument("live server: expected ':' after ']' in '" + std::string(text) +
                                    "'");
      }
      config.port = parse_port(rest.substr(1), text);
    }
    return;
  }
  const auto colon = text.rfind(':');
  if (colon == std::string_view::npos) {
    if (all_digits(text)) {
      config.port = parse_port(text, text);
    } else {
      config.address = std::string(text);
    }
    return;
  }
  if (text.find(':') != colon) {  // bare IPv6 without brackets
    config.address = std::string(text);
    return;
  }
  if (colon > 0) config.address = std::string(text.substr(0, colon));
  config.port = parse_port(text.substr(colon + 1), text);
}

}  // namespace openmaster::live
