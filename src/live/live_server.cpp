// LiveServer: Foxglove WebSocket protocol and static HTTP over Boost.Beast, one server thread.

#include "live/live_server.hpp"

// GCC 12 reports -Wmaybe-uninitialized inside Boost.Beast's HTTP parser (boost::optional
// return in basic_parser::content_length) when inlined into this file; it is a known false
// positive of the library headers, not of this file.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <utility>  // before asio: it uses std::exchange

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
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
using tcp = asio::ip::tcp;
using nlohmann::json;

namespace {

constexpr std::string_view kSubprotocolSdk = "foxglove.sdk.v1";
constexpr std::string_view kSubprotocolClassic = "foxglove.websocket.v1";
constexpr uint8_t kOpMessageData = 0x01;        // server → client
constexpr uint8_t kOpClientMessageData = 0x01;  // client → server
constexpr std::size_t kMaxDrainPerTick = 1u << 16;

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

class WsSession;

struct LiveServer::Impl {
  Impl(SchemaCatalogue cat, LiveServerConfig cfg)
      : catalogue(std::move(cat)), config(std::move(cfg)), timer(io) {}

  uint16_t add_channel(Channel c);
  void start();
  void stop();
  void accept();
  void drain_tick();
  void drain();
  void remove(const std::shared_ptr<WsSession>& s);
  void broadcast_json(const std::string& text);

  SchemaCatalogue catalogue;
  LiveServerConfig config;
  asio::io_context io;
  std::optional<tcp::acceptor> acceptor;
  asio::steady_timer timer;
  std::thread thread;

  mutable std::mutex mutex;  // channels, lanes, sessions (never taken by producers)
  std::vector<Channel> channels;
  std::vector<std::unique_ptr<RecordLane>> lanes;
  std::vector<std::shared_ptr<WsSession>> sessions;
  ClientMessageHandler handler;
  RecordSlot slot;

  std::atomic<uint64_t> drained{0}, client_messages{0}, connections{0}, http_requests{0};
  uint32_t next_client_id = 1;
  std::atomic<uint16_t> bound_port{0};
  std::atomic<bool> running{false};
  bool stopped = false;
  int64_t session_start_ns = 0;
};

// One WebSocket client. Lives on the server thread only (except the atomic counters).
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket socket, LiveServer::Impl& server, uint32_t id, std::string subprotocol,
            std::string remote)
      : ws_(std::move(socket)),
        server_(server),
        id_(id),
        subprotocol_(std::move(subprotocol)),
        remote_(std::move(remote)) {}

  void run(http::request<http::string_body> req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(
        websocket::stream_base::decorator([proto = subprotocol_](websocket::response_type& res) {
          res.set(http::field::sec_websocket_protocol, proto);
          res.set(http::field::server, "openmaster");
        }));
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->on_accept();
    });
  }

  // A message data frame for every subscription of this client on `channel`.
  void deliver(uint16_t channel, int64_t log_time_ns, std::span<const uint8_t> payload) {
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

  void send_json(const std::string& text) { enqueue(std::make_shared<std::string>(text), true); }

  void close() {
    closed_ = true;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

  [[nodiscard]] LiveClientStats stats() const {
    LiveClientStats s;
    s.client_id = id_;
    s.subprotocol = subprotocol_;
    s.remote = remote_;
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
      server_.sessions.push_back(shared_from_this());
      json info{{"op", "serverInfo"},
                {"name", server_.config.name},
                {"capabilities", json::array({"clientPublish"})},
                {"supportedEncodings", json::array({"json", "cdr"})},
                {"metadata", json::object({{"subprotocol", subprotocol_}})},
                {"sessionId", std::to_string(server_.session_start_ns)}};
      send_json(info.dump());
      json adv{{"op", "advertise"}, {"channels", json::array()}};
      for (const auto& c : server_.channels) adv["channels"].push_back(channel_json(c));
      send_json(adv.dump());
    }
    do_read();
  }

  void do_read() {
    ws_.async_read(rbuf_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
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
    const auto it = client_channels_.find(channel);
    if (it == client_channels_.end()) {
      status(1, "live server: message on unadvertised client channel " + std::to_string(channel));
      return;
    }
    server_.client_messages.fetch_add(1, std::memory_order_relaxed);
    if (!server_.handler) return;
    LiveClientMessage m;
    m.client_id = id_;
    m.topic = it->second.topic;
    m.encoding = it->second.encoding;
    m.schema_name = it->second.schema_name;
    m.payload = bytes.subspan(5);
    try {
      server_.handler(m);
    } catch (const std::exception& e) {
      status(2, std::string("live server: client message handler failed: ") + e.what());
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
    ws_.async_write(asio::buffer(*queue_.front().data), [self = shared_from_this()](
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
    server_.remove(shared_from_this());
  }

  websocket::stream<beast::tcp_stream> ws_;
  LiveServer::Impl& server_;
  uint32_t id_;
  std::string subprotocol_;
  std::string remote_;
  beast::flat_buffer rbuf_;
  std::deque<Out> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false;
  bool closed_ = false;
  std::map<uint32_t, uint16_t> subscriptions_;  // subscription id → channel id
  std::map<uint32_t, ClientChannel> client_channels_;
  std::atomic<uint64_t> frames_sent_{0}, frames_dropped_{0}, queued_bytes_atomic_{0};
  std::atomic<uint32_t> subscriptions_count_{0};
};

// One plain HTTP connection: serves files, or hands an upgrade over to a WsSession.
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket socket, LiveServer::Impl& server)
      : stream_(std::move(socket)), server_(server) {}

  void run() { do_read(); }

 private:
  void do_read() {
    req_ = {};
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buf_, req_,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) {
                       if (ec) return;
                       self->on_request();
                     });
  }

  void on_request() {
    if (websocket::is_upgrade(req_)) {
      const auto offered = req_[http::field::sec_websocket_protocol];
      const std::string proto = pick_subprotocol(std::string_view(offered.data(), offered.size()));
      if (proto.empty()) {
        respond(http::status::bad_request,
                "expected Sec-WebSocket-Protocol foxglove.sdk.v1 or foxglove.websocket.v1\n",
                "text/plain", false);
        return;
      }
      stream_.expires_never();
      beast::error_code ec;
      const auto ep = stream_.socket().remote_endpoint(ec);
      const std::string remote =
          ec ? "?" : ep.address().to_string() + ":" + std::to_string(ep.port());
      const uint32_t id = server_.next_client_id++;
      std::make_shared<WsSession>(stream_.release_socket(), server_, id, proto, remote)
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
    res->keep_alive(keep_alive);
    const bool head = req_.method() == http::verb::head;
    res->body() = std::move(body);
    res->prepare_payload();
    if (head) res->body().clear();
    http::async_write(
        stream_, *res,
        [self = shared_from_this(), res, keep_alive](beast::error_code ec, std::size_t) {
          if (ec) return;
          if (keep_alive) {
            self->do_read();
          } else {
            beast::error_code e;
            self->stream_.socket().shutdown(tcp::socket::shutdown_send, e);
          }
        });
  }

  beast::tcp_stream stream_;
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

void LiveServer::Impl::remove(const std::shared_ptr<WsSession>& s) {
  std::lock_guard lock(mutex);
  std::erase(sessions, s);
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
    } else {
      std::make_shared<HttpSession>(std::move(s), *this)->run();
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
    std::vector<std::shared_ptr<WsSession>> all;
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

void LiveServer::set_client_message_handler(ClientMessageHandler handler) {
  std::lock_guard lock(impl_->mutex);
  impl_->handler = std::move(handler);
}

void LiveServer::start() { impl_->start(); }
void LiveServer::stop() { impl_->stop(); }
bool LiveServer::running() const noexcept { return impl_->running.load(); }
uint16_t LiveServer::port() const noexcept { return impl_->bound_port.load(); }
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
