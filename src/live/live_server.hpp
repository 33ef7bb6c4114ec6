#pragma once
// LiveServer: the live view of a session, a second sink beside the MCAP recorder. It speaks the
// Foxglove WebSocket protocol (reference/ecosystem.md §5; subprotocols foxglove.sdk.v1 and
// foxglove.websocket.v1, the one the client offers is echoed), advertises the same channels,
// ros2msg schemas and CDR bytes as the recording, and serves the built page (static files) over
// plain HTTP on the same port.
//
//   LiveServer live(catalogue, {.port = 8765, .static_dir = build/web});
//   uint16_t js = live.add_ros2_channel("/openmaster/right/leader/measured_js",
//                                       "sensor_msgs/msg/JointState");
//   live.set_client_message_handler([](const LiveClientMessage& m) { ... });  // server thread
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
// Binding: loopback only (127.0.0.0/8, ::1, "localhost") unless allow_remote is set; anything
// else throws std::invalid_argument before a socket is opened.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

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

struct LiveClientStats {
  uint32_t client_id = 0;
  std::string subprotocol;
  std::string remote;
  uint64_t frames_sent = 0;     // message data frames queued to the socket
  uint64_t frames_dropped = 0;  // message data frames dropped: backlog above client_queue_bytes
  uint64_t queued_bytes = 0;    // current backlog
  uint32_t subscriptions = 0;
};

struct LiveServerStats {
  uint64_t published = 0;                // publish()/lane pushes
  uint64_t dropped_producer = 0;         // lost in a ring (full or oversize): server thread behind
  uint64_t drained = 0;                  // messages taken from the rings
  uint64_t client_messages = 0;          // client-published messages delivered to the handler
  uint64_t connections = 0;              // WebSocket connections accepted so far
  uint64_t http_requests = 0;            // plain HTTP requests served
  std::vector<LiveClientStats> clients;  // connected now
};

class LiveServer {
 public:
  using ClientMessageHandler = std::function<void(const LiveClientMessage&)>;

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

  // Called on the server thread for every client-published message. Set before start().
  void set_client_message_handler(ClientMessageHandler handler);

  // Binds and starts the server thread. Throws std::invalid_argument (non-loopback address
  // without allow_remote, bad address) or std::runtime_error (bind failed: address and errno
  // text).
  void start();
  void stop();  // closes every connection and joins the thread; idempotent
  [[nodiscard]] bool running() const noexcept;
  [[nodiscard]] uint16_t port() const noexcept;  // the bound port (after start)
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
