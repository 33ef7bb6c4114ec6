#pragma once
// LiveServer: the live view of a session, a second sink beside the MCAP recorder. It speaks the
// Foxglove WebSocket protocol (reference/ecosystem.md §5; subprotocols foxglove.sdk.v1 and
// foxglove.websocket.v1, the one the client offers is echoed), advertises the same channels,
// ros2msg schemas and CDR bytes as the recording, and serves the built page (static files) over
// HTTP on the same port — plain on loopback, TLS (https/wss, OpenSSL) when a certificate is
// configured, which --allow-remote requires.
//
//   LiveServer live(catalogue, {.port = 8765, .static_dir = build/web, .token =
//   make_live_token()}); uint16_t js =
//   live.add_ros2_channel("/openmaster/right/leader/measured_js",
//                                       "sensor_msgs/msg/JointState");
//   live.set_command_handler([](const LiveClientMessage& m) { ...; return LiveVerdict{}; });
//   live.start();                                   // binds (setup: throws with the reason)
//   ... in the 200 Hz loop: live.publish(js, t_ns, bytes);   // never blocks, never allocates
//   live.stop();
//
// Producers copy into lock-free rings (record::RecordLane); the server thread drains them and
// queues one frame per subscribed client. A client whose send backlog exceeds
// client_queue_bytes loses frames (counted per client); the producer never waits.
// publish() uses the server's own lane: one producer thread. More producer threads each take
// their own lane with add_lane().
//
// Channel ids: add_ros2_channel() returns 1, 2, … in call order, as McapWriter does, so adding
// the same channels in the same order to the recorder and to the live server gives equal ids.
//
// Access (live_access.hpp): every HTTP request and WebSocket upgrade must carry a Host naming this
// server, and an upgrade from a browser an accepted Origin (else 403, before any protocol
// message). Only a client that presented the session token (`?token=<hex>` on its WebSocket URL)
// in a session that is not read-only is offered `clientPublish`; publications of any other client
// are refused with a status message. Each client's commands pass a token bucket (rate_limit).
// Every command — accepted or refused, with the reason — and every refused connection is counted
// (stats().access) and, with set_record_sink(), written as one JSON record on the session's
// /openmaster/live/commands channel by the server thread (its own lane: the control loops never
// wait for it). The token itself is never recorded.
//
// Binding: loopback only (127.0.0.0/8, ::1, "localhost") unless allow_remote is set; anything
// else throws std::invalid_argument before a socket is opened. allow_remote — serving the view
// and its command channel to other hosts — requires TLS (tls_cert_file + tls_key_file), whatever
// the address: start() refuses plain remote serving, naming why.

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "live/live_access.hpp"
#include "record/recorder.hpp"
#include "record/schema_catalogue.hpp"

namespace openmaster::live {

struct LiveServerConfig {
  std::string address = "127.0.0.1";  // bind address (loopback unless allow_remote)
  uint16_t port = 8765;               // TCP port; 0 = any free port (see LiveServer::port())
  bool allow_remote = false;          // permit a non-loopback bind address
  std::string static_dir;             // built page served at "/" ("" = no page)
  std::string models_dir;             // served at "/models/" (URDFs) ("" = none)
  std::string name = "openmaster";    // serverInfo name
  std::size_t client_queue_bytes = 4u << 20;  // per-client send backlog before dropping, bytes
  int64_t drain_period_ns = 1'000'000;        // how often the server thread drains the rings, ns
  // Commands: only a client presenting `token` may publish; none when read_only or no token.
  std::optional<LiveToken> token;
  bool read_only = false;                    // view only: no client is offered clientPublish
  LiveRateLimit rate_limit;                  // per-client commands
  std::vector<std::string> allowed_origins;  // further WebSocket origins (https://app.foxglove.dev)
  std::vector<std::string> allowed_hosts;    // further Host names of this machine (DNS names)
  std::string tls_cert_file;                 // PEM certificate (chain): serve https/wss
  std::string tls_key_file;                  // PEM private key of tls_cert_file

  template <class V>
  void visit(V& v) {
    v("address", address);
    v("port", port);
    v("allow_remote", allow_remote);
    v("static_dir", static_dir);
    v("models_dir", models_dir);
    v("name", name);
    v("client_queue_bytes", client_queue_bytes);
    v("drain_period_ns", drain_period_ns);
    v("read_only", read_only);
    v("rate_limit", rate_limit);
    v("tls_cert_file", tls_cert_file);
    v("tls_key_file", tls_key_file);
  }
};

// "ADDR:PORT", ":PORT", "PORT" or "ADDR" (IPv6 as "[::1]:PORT") into config.address/port.
// Throws std::invalid_argument naming the text on a malformed value.
void parse_listen_address(std::string_view text, LiveServerConfig& config);

// True for 127.0.0.0/8, ::1, "localhost". Throws std::invalid_argument when `address` is not
// an IP address or "localhost".
bool is_loopback_address(std::string_view address);

// A message a client published on a channel it advertised (clientAdvertise + clientPublish).
// Views are valid during the callback only.
struct LiveClientMessage {
  uint32_t client_id = 0;
  std::string_view topic;
  std::string_view encoding;  // "json" or "cdr"
  std::string_view schema_name;
  std::span<const uint8_t> payload;
};

// What a command handler decided about one client message (kNone: accepted). `message` is sent
// to that client as a warning status when refused.
struct LiveVerdict {
  LiveRefusal reason = LiveRefusal::kNone;
  std::string message;
};

// The recording channel of the command records: one JSON object per command or refused
// connection, {"client","remote","event" (command|upgrade|http),"topic","cmd","side","accepted",
// "reason","detail"}; its log time is the session time of the newest message the server has
// streamed (the server thread's view of the session clock, at most one drain period behind).
inline constexpr std::string_view kLiveCommandsTopic = "/openmaster/live/commands";
inline constexpr std::string_view kLiveCommandRecordSchema = "openmaster/LiveCommandRecord";
// The JSON Schema (jsonschema encoding) of a record.
std::string_view live_command_record_schema();

struct LiveAccessStats {
  uint64_t accepted = 0;  // commands handed on (handler accepted)
  // Refusals by LiveRefusal (index 0 unused): origin and host count refused connections and page
  // requests, the others refused commands.
  std::array<uint64_t, kLiveRefusalCount> refused{};
  uint64_t records_dropped = 0;  // command records the record lane could not take
  // The most publications one client made within one whole second of the steady clock (what
  // the rate limit is set against: the page's measured rate).
  uint32_t peak_client_commands_per_s = 0;
};

struct LiveClientStats {
  uint32_t client_id = 0;
  std::string subprotocol;
  std::string remote;
  bool may_command = false;  // presented the token (offered clientPublish)
  uint64_t commands = 0;     // publications accepted
  uint64_t commands_refused = 0;
  uint64_t frames_sent = 0;     // message data frames queued to the socket
  uint64_t frames_dropped = 0;  // message data frames dropped: backlog above client_queue_bytes
  uint64_t queued_bytes = 0;    // current backlog
  uint32_t subscriptions = 0;
};

struct LiveServerStats {
  uint64_t published = 0;         // publish()/lane pushes
  uint64_t dropped_producer = 0;  // lost in a ring (full or oversize): server thread behind
  uint64_t drained = 0;           // messages taken from the rings
  uint64_t client_messages = 0;   // client-published messages delivered to the handler
  uint64_t connections = 0;       // WebSocket connections accepted so far
  uint64_t http_requests = 0;     // plain HTTP requests served
  LiveAccessStats access;
  std::vector<LiveClientStats> clients;  // connected now
};

class LiveServer {
 public:
  using ClientMessageHandler = std::function<void(const LiveClientMessage&)>;
  using CommandHandler = std::function<LiveVerdict(const LiveClientMessage&)>;

  explicit LiveServer(record::SchemaCatalogue catalogue, LiveServerConfig config = {});
  ~LiveServer();
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  // A CDR channel with the catalogue's ros2msg schema for `type`. Before or after start()
  // (connected clients get an advertise). Throws std::out_of_range on an unknown type.
  uint16_t add_ros2_channel(std::string_view topic, std::string_view type);
  // Any channel (e.g. replaying a recording's own schemas).
  uint16_t add_channel(std::string_view topic, std::string_view encoding,
                       std::string_view schema_name, std::string_view schema_encoding,
                       std::string_view schema);
  // A ring for one more producer thread; valid until the server dies.
  record::RecordLane& add_lane();

  // Producer side (one thread; others use their own lane): queue `payload` for channel
  // `channel_id`. False when the ring is full or the payload is larger than a slot (counted).
  // Never blocks, never allocates.
  bool publish(uint16_t channel_id, int64_t log_time_ns,
               std::span<const uint8_t> payload) noexcept {
    return default_lane_->push(channel_id, 0, log_time_ns, log_time_ns, payload);
  }
  template <typename Msg>
  bool publish_message(uint16_t channel_id, int64_t log_time_ns, const Msg& message) noexcept {
    return default_lane_->push_message(channel_id, 0, log_time_ns, log_time_ns, message);
  }

  // Called on the server thread for every client-published message that passed the token and
  // rate checks; its verdict is counted and recorded. Set before start().
  void set_command_handler(CommandHandler handler);
  // The same for a handler that accepts every message it is given.
  void set_client_message_handler(ClientMessageHandler handler);
  // Where the server thread writes the command records (a lane of its own; channel_id a JSON
  // channel of the recording with live_command_record_schema()). Set before start().
  void set_record_sink(record::RecordLane& lane, uint16_t channel_id);

  // Binds and starts the server thread. Throws std::invalid_argument (non-loopback address
  // without allow_remote, allow_remote without TLS, a certificate or key that does not load, bad
  // address) or std::runtime_error (bind failed: address and errno text).
  void start();
  void stop();  // closes every connection and joins the thread; idempotent
  [[nodiscard]] bool running() const noexcept;
  [[nodiscard]] uint16_t port() const noexcept;  // the bound port (after start)
  [[nodiscard]] bool tls() const noexcept;       // serving https/wss
  [[nodiscard]] const LiveServerConfig& config() const noexcept;
  [[nodiscard]] LiveServerStats stats() const;

  // Broadcasts a status message (level 0 info, 1 warning, 2 error) to every client.
  void send_status(int level, std::string_view message);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
  record::RecordLane* default_lane_ = nullptr;
};

}  // namespace openmaster::live
