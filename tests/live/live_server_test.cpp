// LiveServer: loopback-only binding, address parsing, the HTTP side (page, models, refusals),
// the subprotocol handshake, and the property that matters most: a connected client that never
// reads cannot slow a 1 kHz producer (every publish returns at once, drops are counted for that
// client, the producer's ring never fills, nothing is allocated on the producer thread).

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <ctime>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "live/live_server.hpp"
#include "live_fixture_test.hpp"
#include "support/alloc_guard.hpp"

namespace openmaster::live {
using namespace ::openmaster::record;  // the recording side of the live view
namespace {

// This thread's voluntary context switches so far (it gave up the CPU: a wait or a sleep).
long voluntary_switches() {
  rusage ru{};
  getrusage(RUSAGE_THREAD, &ru);
  return ru.ru_nvcsw;
}

// This thread's CPU time so far (ns).
int64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

using Clock = std::chrono::steady_clock;

// A raw TCP client (so the test controls exactly when it reads: here, never).
class RawClient {
 public:
  explicit RawClient(uint16_t port, int rcvbuf_bytes = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (rcvbuf_bytes > 0) {
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof rcvbuf_bytes);
    }
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      throw std::runtime_error("connect failed");
    }
    timeval tv{2, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawClient() { ::close(fd_); }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;

  void send_all(std::string_view s) const {
    while (!s.empty()) {
      const ssize_t n = ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL);
      if (n <= 0) throw std::runtime_error("send failed");
      s.remove_prefix(static_cast<std::size_t>(n));
    }
  }
  // Reads until `marker` is seen (or timeout / close).
  std::string read_until(std::string_view marker) const {
    std::string out;
    std::array<char, 4096> buf{};
    while (out.find(marker) == std::string::npos) {
      const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
      if (n <= 0) break;
      out.append(buf.data(), static_cast<std::size_t>(n));
    }
    return out;
  }
  // A masked client text frame (RFC 6455 §5.3).
  void send_text(std::string_view payload) const {
    std::string f;
    f += static_cast<char>(0x81);
    if (payload.size() < 126) {
      f += static_cast<char>(0x80 | payload.size());
    } else {
      f += static_cast<char>(0x80 | 126);
      f += static_cast<char>((payload.size() >> 8) & 0xff);
      f += static_cast<char>(payload.size() & 0xff);
    }
    const std::array<uint8_t, 4> mask{0x12, 0x34, 0x56, 0x78};
    for (const uint8_t m : mask) f += static_cast<char>(m);
    for (std::size_t i = 0; i < payload.size(); ++i) {
      f += static_cast<char>(static_cast<uint8_t>(payload[i]) ^ mask[i % 4]);
    }
    send_all(f);
  }

 private:
  int fd_ = -1;
};

// A WebSocket upgrade to 127.0.0.1:port; `extra`: further header lines ("Origin: …\r\n").
std::string upgrade_request(uint16_t port, std::string_view protocols, std::string_view extra = "",
                            std::string_view host = "") {
  std::string r = "GET / HTTP/1.1\r\nHost: " +
                  (host.empty() ? "127.0.0.1:" + std::to_string(port) : std::string(host)) +
                  "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";
  if (!protocols.empty()) r += "Sec-WebSocket-Protocol: " + std::string(protocols) + "\r\n";
  return r + std::string(extra) + "\r\n";
}

LiveServerConfig ephemeral() {
  LiveServerConfig c;
  c.port = 0;
  return c;
}

TEST(LiveServerAddress, ParsesListenForms) {
  LiveServerConfig c;
  parse_listen_address("127.0.0.1:9001", c);
  EXPECT_EQ(c.address, "127.0.0.1");
  EXPECT_EQ(c.port, 9001);
  parse_listen_address(":9002", c);
  EXPECT_EQ(c.address, "127.0.0.1");
  EXPECT_EQ(c.port, 9002);
  parse_listen_address("9003", c);
  EXPECT_EQ(c.port, 9003);
  parse_listen_address("[::1]:9004", c);
  EXPECT_EQ(c.address, "::1");
  EXPECT_EQ(c.port, 9004);
  parse_listen_address("localhost", c);
  EXPECT_EQ(c.address, "localhost");
  EXPECT_EQ(c.port, 9004);
  EXPECT_THROW(parse_listen_address("127.0.0.1:70000", c), std::invalid_argument);
  EXPECT_THROW(parse_listen_address("127.0.0.1:x", c), std::invalid_argument);
  EXPECT_THROW(parse_listen_address("[::1", c), std::invalid_argument);
}

TEST(LiveServerAddress, LoopbackClassification) {
  EXPECT_TRUE(is_loopback_address("127.0.0.1"));
  EXPECT_TRUE(is_loopback_address("127.1.2.3"));
  EXPECT_TRUE(is_loopback_address("::1"));
  EXPECT_TRUE(is_loopback_address("localhost"));
  EXPECT_FALSE(is_loopback_address("0.0.0.0"));
  EXPECT_FALSE(is_loopback_address("192.168.1.20"));
  EXPECT_FALSE(is_loopback_address("::"));
  EXPECT_THROW((void)is_loopback_address("not-an-address"), std::invalid_argument);
}

TEST(LiveServerBind, RefusesNonLoopbackWithoutFlag) {
  for (const char* addr : {"0.0.0.0", "192.168.1.20", "::"}) {
    LiveServerConfig c = ephemeral();
    c.address = addr;
    LiveServer s(SchemaCatalogue::standard(), c);
    try {
      s.start();
      ADD_FAILURE() << "bound " << addr << " without allow_remote";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("not a loopback address"), std::string::npos) << what;
      EXPECT_NE(what.find("allow_remote"), std::string::npos) << what;
      EXPECT_NE(what.find(addr), std::string::npos) << what;
    }
    EXPECT_FALSE(s.running());
  }
}

// allow_remote permits any address, but only over TLS (issue 18): plain remote serving is refused
// before a socket opens, saying why. (The TLS session itself: test_live LiveUiRemote.*.)
TEST(LiveServerBind, AllowRemoteBindsAnyAddressOnlyOverTls) {
  LiveServerConfig c = ephemeral();
  c.address = "0.0.0.0";
  c.allow_remote = true;
  LiveServer s(SchemaCatalogue::standard(), c);
  try {
    s.start();
    ADD_FAILURE() << "served 0.0.0.0 in clear text";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("clear text"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(s.running());
  EXPECT_EQ(s.port(), 0);
}

TEST(LiveServerBind, PortInUseIsAClearError) {
  LiveServer a(SchemaCatalogue::standard(), ephemeral());
  a.start();
  LiveServerConfig c;
  c.port = a.port();
  LiveServer b(SchemaCatalogue::standard(), c);
  try {
    b.start();
    ADD_FAILURE() << "second bind on port " << c.port << " succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(c.port)), std::string::npos) << e.what();
  }
}

TEST(LiveServerHttp, ServesPageAndModelsAndRefusesEscapes) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("om_live_http_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "page");
  std::filesystem::create_directories(dir / "models");
  std::ofstream(dir / "page/index.html") << "<html>openmaster-page</html>";
  std::ofstream(dir / "models/arm.urdf") << "<robot name=\"arm\"/>";
  std::ofstream(dir / "secret.txt") << "secret";
  LiveServerConfig c = ephemeral();
  c.static_dir = (dir / "page").string();
  c.models_dir = (dir / "models").string();
  LiveServer s(SchemaCatalogue::standard(), c);
  s.start();
  const std::string port = std::to_string(s.port());
  auto get = [&](const std::string& path, const std::string& host = "") {
    RawClient cl(s.port());
    cl.send_all("GET " + path + " HTTP/1.1\r\nHost: " +
                (host.empty() ? "127.0.0.1:" + port : host) + "\r\nConnection: close\r\n\r\n");
    return cl.read_until("\r\n\r\n<never>");
  };
  const std::string index = get("/");
  EXPECT_NE(index.find("200 OK"), std::string::npos) << index;
  EXPECT_NE(index.find("text/html"), std::string::npos) << index;
  EXPECT_NE(index.find("openmaster-page"), std::string::npos) << index;
  // The page's URL carries the session token: no Referer may carry it on.
  EXPECT_NE(index.find("Referrer-Policy: no-referrer"), std::string::npos) << index;
  EXPECT_NE(get("/", "localhost:" + port).find("openmaster-page"), std::string::npos);
  // DNS rebinding: the page under another name (or another port) is refused.
  for (const std::string& host :
       std::vector<std::string>{"rebind.attacker.example:" + port, "127.0.0.1", "x",
                                "127.0.0.1:" + std::to_string(s.port() + 1)}) {
    const std::string r = get("/", host);
    EXPECT_NE(r.find("403"), std::string::npos) << host << ": " << r;
    EXPECT_EQ(r.find("openmaster-page"), std::string::npos) << host;
  }
  EXPECT_EQ(s.stats().access.refused[static_cast<std::size_t>(LiveRefusal::kHost)], 4u);
  const std::string urdf = get("/models/arm.urdf");
  EXPECT_NE(urdf.find("200 OK"), std::string::npos) << urdf;
  EXPECT_NE(urdf.find("<robot name=\"arm\"/>"), std::string::npos) << urdf;
  EXPECT_NE(get("/missing.js").find("404"), std::string::npos);
  const std::string escape = get("/../secret.txt");
  EXPECT_EQ(escape.find("secret"), std::string::npos) << escape;
  EXPECT_NE(escape.find("400"), std::string::npos) << escape;
  EXPECT_EQ(get("/%2e%2e/secret.txt").find("secret\n"), std::string::npos);
  EXPECT_GE(s.stats().http_requests, 5u);
  s.stop();
  std::filesystem::remove_all(dir);
}

TEST(LiveServerHandshake, EchoesEitherSubprotocolAndRefusesOthers) {
  LiveServer s(SchemaCatalogue::standard(), ephemeral());
  s.add_ros2_channel("/openmaster/right/leader/measured_js", "sensor_msgs/msg/JointState");
  s.start();
  for (const std::string proto : {"foxglove.sdk.v1", "foxglove.websocket.v1"}) {
    RawClient cl(s.port());
    cl.send_all(upgrade_request(s.port(), "x-other, " + proto));
    const std::string r = cl.read_until("\"advertise\"");
    EXPECT_NE(r.find("101 Switching Protocols"), std::string::npos) << r;
    EXPECT_NE(r.find("Sec-WebSocket-Protocol: " + proto), std::string::npos) << r;
    EXPECT_NE(r.find("\"serverInfo\""), std::string::npos) << r;
    EXPECT_NE(r.find("/openmaster/right/leader/measured_js"), std::string::npos) << r;
    EXPECT_NE(r.find("\"schemaEncoding\":\"ros2msg\""), std::string::npos) << r;
  }
  {
    RawClient cl(s.port());
    cl.send_all(upgrade_request(s.port(), "x-other"));
    const std::string r = cl.read_until("\r\n\r\n");
    EXPECT_NE(r.find("400"), std::string::npos) << r;
  }
  {
    RawClient cl(s.port());
    cl.send_all(upgrade_request(s.port(), ""));
    EXPECT_NE(cl.read_until("\r\n\r\n").find("400"), std::string::npos);
  }
}

// Gates 1 and 2 at the upgrade: a browser page of another origin (cross-site WebSocket
// hijacking) or under another Host name (DNS rebinding) gets 403 and no protocol message; the
// page's own origin (any of the loopback names) and a native client without Origin connect.
TEST(LiveServerHandshake, RefusesForeignOriginsAndHostsBeforeAnyProtocolMessage) {
  LiveServerConfig c = ephemeral();
  c.allowed_origins = {"https://app.foxglove.dev"};
  LiveServer s(SchemaCatalogue::standard(), c);
  s.add_ros2_channel("/openmaster/right/leader/measured_js", "sensor_msgs/msg/JointState");
  s.start();
  const std::string port = std::to_string(s.port());
  auto handshake = [&](const std::string& extra, const std::string& host = "") {
    RawClient cl(s.port());
    cl.send_all(upgrade_request(s.port(), "foxglove.sdk.v1", extra, host));
    return cl.read_until("\"advertise\"");
  };
  for (const std::string& origin : std::vector<std::string>{
           "http://attacker.example", "http://127.0.0.1:" + std::to_string(s.port() + 1),
           "https://127.0.0.1:" + port, "null", "http://127.0.0.1:" + port + ".attacker.example"}) {
    const std::string r = handshake("Origin: " + origin + "\r\n");
    EXPECT_NE(r.rfind("HTTP/1.1 403", 0), std::string::npos) << origin << ": " << r;
    EXPECT_EQ(r.find("serverInfo"), std::string::npos) << origin;
  }
  for (const std::string& host :
       std::vector<std::string>{"attacker.example:" + port, "127.0.0.1"}) {
    const std::string r = handshake("Origin: http://" + host + "\r\n", host);
    EXPECT_NE(r.rfind("HTTP/1.1 403", 0), std::string::npos) << host << ": " << r;
    EXPECT_EQ(r.find("serverInfo"), std::string::npos) << host;
  }
  for (const std::string& extra : std::vector<std::string>{
           "Origin: http://127.0.0.1:" + port + "\r\n", "Origin: http://localhost:" + port + "\r\n",
           std::string("Origin: https://app.foxglove.dev\r\n"), std::string()}) {
    const std::string r = handshake(extra);
    EXPECT_NE(r.find("101 Switching Protocols"), std::string::npos) << extra << ": " << r;
    EXPECT_NE(r.find("serverInfo"), std::string::npos) << extra;
    // No token configured: nobody is offered clientPublish.
    EXPECT_EQ(r.find("clientPublish"), std::string::npos) << r;
  }
  const LiveServerStats st = s.stats();
  EXPECT_EQ(st.access.refused[static_cast<std::size_t>(LiveRefusal::kOrigin)], 5u);
  EXPECT_EQ(st.access.refused[static_cast<std::size_t>(LiveRefusal::kHost)], 2u);
  EXPECT_EQ(st.connections, 4u);
}

TEST(LiveServerBackpressure, StalledClientNeverBlocksA1kHzProducer) {
  LiveServerConfig c = ephemeral();
  c.client_queue_bytes = 256 * 1024;
  LiveServer s(live_test::project_catalogue(), c);
  std::vector<uint16_t> channels;
  for (const char* side : {"right", "left"}) {
    channels.push_back(
        s.add_ros2_channel(session::topic(side, session::kWrist), session::kWrist.type));
    channels.push_back(s.add_ros2_channel(session::topic(side, session::kMasterState),
                                          session::kMasterState.type));
  }
  s.start();

  // A client that completes the handshake, subscribes to everything with a tiny receive buffer,
  // then never reads again.
  RawClient stalled(s.port(), 4096);
  stalled.send_all(upgrade_request(s.port(), "foxglove.sdk.v1"));
  ASSERT_NE(stalled.read_until("\"advertise\"").find("101"), std::string::npos);
  std::string sub = R"({"op":"subscribe","subscriptions":[)";
  for (std::size_t i = 0; i < channels.size(); ++i) {
    if (i > 0) sub += ",";
    sub +=
        "{\"id\":" + std::to_string(10 + i) + ",\"channelId\":" + std::to_string(channels[i]) + "}";
  }
  stalled.send_text(sub + "]}");
  const auto subscribed_by = Clock::now() + std::chrono::seconds(3);
  while (Clock::now() < subscribed_by &&
         (s.stats().clients.empty() || s.stats().clients[0].subscriptions < channels.size())) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(s.stats().clients.size(), 1u);
  ASSERT_EQ(s.stats().clients[0].subscriptions, channels.size());

  std::array<uint8_t, 900> payload{};
  std::mt19937 rng(7);
  for (auto& b : payload) b = static_cast<uint8_t>(rng());
  constexpr int kTicks = 3000;  // 3 s at 1 kHz
  constexpr auto kPeriod = std::chrono::microseconds(1000);
  int refused = 0;
  int missed_deadlines = 0;
  int64_t worst_publish_ns = 0;
  int64_t worst_tick_cpu_ns = 0;
  int64_t allocations = 0;
  long blocking_switches = 0;
  auto next = Clock::now();
  for (int k = 0; k < kTicks; ++k) {
    next += kPeriod;
    const auto tick_start = Clock::now();
    const long switches_before = voluntary_switches();
    const int64_t cpu_before = thread_cpu_ns();
    {
      openmaster::test::AllocGuard guard;
      for (const uint16_t ch : channels) {
        const auto t0 = Clock::now();
        if (!s.publish(ch, k * 1'000'000LL, payload)) ++refused;
        worst_publish_ns = std::max<int64_t>(
            worst_publish_ns,
            std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count());
      }
      allocations += guard.allocations();
    }
    // Never blocking, as the kernel counts it: a publish that waited on a lock, the socket or
    // the disk would have given up the CPU (a voluntary context switch). Being preempted by
    // another process is involuntary and not counted; the wall-clock figures, which include
    // it, are printed, not asserted (a shared 2-core machine preempts at will).
    worst_tick_cpu_ns = std::max(worst_tick_cpu_ns, thread_cpu_ns() - cpu_before);
    blocking_switches += voluntary_switches() - switches_before;
    if (Clock::now() - tick_start > kPeriod) ++missed_deadlines;
    std::this_thread::sleep_until(next);
  }
  // The server thread drains the producer ring on its own schedule.
  const auto drained_by = Clock::now() + std::chrono::seconds(10);
  while (Clock::now() < drained_by && s.stats().drained < s.stats().published) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const LiveServerStats st = s.stats();
  ASSERT_EQ(st.clients.size(), 1u);
  const LiveClientStats& cl = st.clients[0];
  std::printf(
      "stalled client: %llu frames queued, %llu dropped, backlog %llu B; producer: worst "
      "publish %.1f us wall, worst tick %.1f us CPU, %d ticks over 1 ms wall (preemption "
      "included), %ld blocking context switches, %d refused\n",
      static_cast<unsigned long long>(cl.frames_sent),
      static_cast<unsigned long long>(cl.frames_dropped),
      static_cast<unsigned long long>(cl.queued_bytes),
      static_cast<double>(worst_publish_ns) * 1e-3, static_cast<double>(worst_tick_cpu_ns) * 1e-3,
      missed_deadlines, blocking_switches, refused);
  EXPECT_EQ(refused, 0);
  EXPECT_EQ(st.dropped_producer, 0u);
  EXPECT_EQ(st.published, static_cast<uint64_t>(kTicks) * channels.size());
  EXPECT_EQ(st.drained, st.published);
  EXPECT_EQ(allocations, 0);
  // The client's share: everything it was subscribed to was either queued or dropped, and the
  // backlog stayed within its bound.
  EXPECT_EQ(cl.frames_sent + cl.frames_dropped, st.published);
  EXPECT_GT(cl.frames_dropped, st.published / 2);
  EXPECT_LE(cl.queued_bytes, c.client_queue_bytes);
  EXPECT_EQ(blocking_switches, 0);
  EXPECT_LT(worst_tick_cpu_ns, 1'000'000);  // a tick's publishing well inside a 1 ms period
  s.stop();
}

}  // namespace
}  // namespace openmaster::live
