// The live view's command channel (issue 18): who may connect (Host, Origin), who may command
// (the session token), view-only sessions, the per-client rate limit, remote serving over TLS
// only, and the accounting — every command and refused connection counted and recorded with the
// client's id and the reason, the token never recorded. The clients are independent: the npm
// Foxglove client (@foxglove/ws-protocol over `ws`, tests/live/live_js/foxglove_client.mjs),
// which sends a browser's Origin header on request, and raw sockets.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "live/live_access.hpp"
#include "live/live_replay.hpp"
#include "live/live_server.hpp"
#include "live/live_ui.hpp"
#include "live_fixture_test.hpp"

namespace openmaster::live {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

uint64_t refused(const LiveAccessStats& a, LiveRefusal r) {
  return a.refused[static_cast<std::size_t>(r)];
}

// ---------------------------------------------------------------------------------------------
// The gates as functions.

TEST(LiveAccessToken, MakesDistinctTokensAndRoundTripsHex) {
  const LiveToken a = make_live_token();
  const LiveToken b = make_live_token();
  EXPECT_FALSE(tokens_equal(a, b));  // 2^-128 to fail by chance
  const std::string hex = token_hex(a);
  EXPECT_EQ(hex.size(), 32u);
  EXPECT_EQ(hex.find_first_not_of("0123456789abcdef"), std::string::npos) << hex;
  const auto back = parse_token_hex(" " + hex + "\n");
  ASSERT_TRUE(back);
  EXPECT_TRUE(tokens_equal(*back, a));
  std::string upper = hex;
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_TRUE(parse_token_hex(upper));
  EXPECT_FALSE(parse_token_hex(hex.substr(1)));
  EXPECT_FALSE(parse_token_hex(hex + "0"));
  EXPECT_FALSE(parse_token_hex(hex.substr(1) + "g"));
  LiveToken c = a;
  c[15] ^= 1;  // the last byte only differs
  EXPECT_FALSE(tokens_equal(a, c));
}

TEST(LiveAccessToken, TokenFileIsValidatedNamingTheFile) {
  const fs::path dir = fs::temp_directory_path() / ("om_token_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string hex = token_hex(make_live_token());
  std::ofstream(dir / "good") << hex << "\n";
  std::ofstream(dir / "short") << hex.substr(4) << "\n";
  EXPECT_EQ(token_hex(read_token_file((dir / "good").string())), hex);
  for (const fs::path& p : {dir / "short", dir / "missing"}) {
    try {
      (void)read_token_file(p.string());
      ADD_FAILURE() << p << " accepted";
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(p.string()), std::string::npos) << what;
      EXPECT_EQ(what.find(hex.substr(4)), std::string::npos) << "echoes the content: " << what;
    }
  }
  fs::remove_all(dir);
}

TEST(LiveAccessToken, QueryParameter) {
  EXPECT_EQ(query_parameter("/?token=ab12", "token").value_or("-"), "ab12");
  EXPECT_EQ(query_parameter("/?x=1&token=cd&y", "token").value_or("-"), "cd");
  EXPECT_FALSE(query_parameter("/", "token"));
  EXPECT_FALSE(query_parameter("/?tokens=1", "token"));
}

TEST(LiveAccessGates, HostNamesThisServerOnly) {
  LiveHostPolicy p;
  p.bound_address = "127.0.0.1";
  p.port = 8765;
  p.names = {"Console.Lab"};
  for (const char* ok :
       {"127.0.0.1:8765", "localhost:8765", "LOCALHOST:8765", "[::1]:8765", "console.lab:8765"}) {
    EXPECT_TRUE(host_allowed(ok, p)) << ok;
  }
  for (const char* bad : {"attacker.example:8765", "127.0.0.1", "127.0.0.1:8766", "10.0.0.5:8765",
                          "", "127.0.0.1:8765:1", "[::1", "localhost.attacker.example:8765"}) {
    EXPECT_FALSE(host_allowed(bad, p)) << bad;
  }
  LiveHostPolicy w = p;  // wildcard bind: IP literals (cannot be rebound), never other names
  w.bound_address = "0.0.0.0";
  EXPECT_TRUE(host_allowed("192.168.1.20:8765", w));
  EXPECT_TRUE(host_allowed("[fe80::1]:8765", w));
  EXPECT_FALSE(host_allowed("rebind.attacker.example:8765", w));
  LiveHostPolicy t = p;  // TLS on 443: a Host without port means 443
  t.port = 443;
  t.tls = true;
  EXPECT_TRUE(host_allowed("localhost", t));
}

TEST(LiveAccessGates, OriginIsThePagesOwnOrAConfiguredOne) {
  LiveHostPolicy p;
  p.bound_address = "127.0.0.1";
  p.port = 8765;
  p.origins = {"https://app.foxglove.dev"};
  for (const char* ok : {"http://127.0.0.1:8765", "http://localhost:8765", "http://[::1]:8765",
                         "https://app.foxglove.dev", "HTTPS://APP.FOXGLOVE.DEV/"}) {
    EXPECT_TRUE(origin_allowed(ok, p)) << ok;
  }
  for (const char* bad : {"http://attacker.example", "null", "", "https://127.0.0.1:8765",
                          "http://127.0.0.1:8766", "http://127.0.0.1:8765/x", "file://",
                          "http://app.foxglove.dev", "https://app.foxglove.dev.attacker.example"}) {
    EXPECT_FALSE(origin_allowed(bad, p)) << bad;
  }
  p.tls = true;
  EXPECT_TRUE(origin_allowed("https://127.0.0.1:8765", p));
  EXPECT_FALSE(origin_allowed("http://127.0.0.1:8765", p));
}

TEST(LiveAccessRate, TokenBucketAllowsTheBurstThenTheRate) {
  LiveTokenBucket b({.rate_hz = 100.0, .burst = 10.0});
  int64_t t = 1'000'000'000;
  int ok = 0;
  for (int i = 0; i < 50; ++i) ok += b.take(t) ? 1 : 0;
  EXPECT_EQ(ok, 10);
  ok = 0;
  for (int i = 0; i < 200; ++i) {  // 2 s at 100 Hz
    t += 10'000'000;
    ok += b.take(t) ? 1 : 0;
  }
  EXPECT_EQ(ok, 200);
  ok = 0;
  for (int i = 0; i < 400; ++i) {  // 2 s at 200 Hz: half refused
    t += 5'000'000;
    ok += b.take(t) ? 1 : 0;
  }
  EXPECT_NEAR(ok, 200, 2);
}

// ---------------------------------------------------------------------------------------------
// A LiveUi (the `--ui` attachment) streaming a recording, with a record lane of its own.

struct Session {
  explicit Session(LiveUiOptions o, const std::string& tag) {
    file = fs::temp_directory_path() /
           ("om_live_access_" + std::to_string(::getpid()) + "_" + tag + ".mcap");
    channels = live_test::write_session(file);
    if (!reader.open(file).ok()) throw std::runtime_error("cannot read " + file.string());
    o.enabled = true;
    ui = std::make_unique<LiveUi>(o, OPENMASTER_SOURCE_DIR, "openmaster test");
    ui->accept_only({LiveCommandKind::kEngage, LiveCommandKind::kRelease, LiveCommandKind::kDisable,
                     LiveCommandKind::kEstop, LiveCommandKind::kHand},
                    "the test's console side");
    map = advertise_recording(reader, ui->server());
    ui->server().set_record_sink(*records, 99);
    ui->start();
    replay = std::thread([this] {
      LiveReplayOptions opt;
      opt.speed = 2.0;
      opt.loop = true;
      (void)replay_recording(reader, ui->server(), map, opt, stop);
    });
  }
  ~Session() {
    stop = true;
    if (replay.joinable()) replay.join();
    ui->stop();
    fs::remove(file);
  }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  [[nodiscard]] std::string hostport() const {
    return ui->server().config().address + ":" + std::to_string(ui->server().port());
  }
  // The command records written so far (JSON objects, in order).
  std::vector<json> take_records() {
    std::vector<json> out;
    record::RecordSlot slot;
    while (records->pop(slot)) {
      EXPECT_EQ(slot.channel_id, 99);
      const std::string text(reinterpret_cast<const char*>(slot.bytes.data()), slot.size);
      raw_records += text + "\n";
      out.push_back(json::parse(text, nullptr, false));
    }
    return out;
  }
  std::vector<LiveCommand> polled() {
    std::vector<LiveCommand> out;
    LiveCommand c;
    while (ui->poll(c)) out.push_back(c);
    return out;
  }

  fs::path file;
  int channels = 0;
  record::McapReader reader;
  std::unique_ptr<LiveUi> ui;
  std::map<uint16_t, uint16_t> map;
  // (4 MiB: not on the stack)
  std::unique_ptr<record::RecordLane> records = std::make_unique<record::RecordLane>();
  std::string raw_records;
  std::atomic<bool> stop{false};
  std::thread replay;
};

LiveUiOptions loopback() {
  LiveUiOptions o;
  o.listen = "127.0.0.1:0";
  o.web_dir = "";
  return o;
}

struct ClientRun {
  int exit_code = -1;
  json out;  // the client's summary (discarded when it printed none)
  std::string output;
};

// The npm Foxglove client: `env` is prefixed to the command (OM_ORIGIN=…, OM_FORCE_PUBLISH=1).
ClientRun foxglove_client(const std::string& url, const json& commands, const std::string& env,
                          int min_per_topic = 20) {
  const auto r = live_test::run_command(
      env + " node '" + (live_test::kLiveJsDir / "foxglove_client.mjs").string() + "' '" + url +
      "' foxglove.sdk.v1 " + std::to_string(min_per_topic) + " 20000 '" + commands.dump() + "'");
  ClientRun c;
  c.exit_code = r.exit_code;
  c.output = r.output;
  const auto at = r.output.rfind("{\"subprotocol\"");
  if (at != std::string::npos) {
    c.out = json::parse(r.output.substr(at, r.output.find('\n', at) - at), nullptr, false);
  } else {
    c.out = json::value_t::discarded;
  }
  return c;
}

// Every channel of the recording was decoded at least `n` times, without errors.
void expect_read_every_channel(const ClientRun& c, int channels, int n = 20) {
  ASSERT_FALSE(c.out.is_discarded()) << c.output;
  ASSERT_EQ(c.out["channels"].size(), static_cast<std::size_t>(channels)) << c.output;
  for (const auto& [topic, t] : c.out["topics"].items()) {
    EXPECT_GE(t["count"].get<int>(), n) << topic;
    EXPECT_TRUE(t["errors"].empty()) << topic;
  }
}

bool offered_publish(const ClientRun& c) {
  const auto& caps = c.out["serverInfo"]["capabilities"];
  return std::find(caps.begin(), caps.end(), "clientPublish") != caps.end();
}

std::string statuses(const ClientRun& c) {
  std::string s;
  for (const auto& st : c.out["statuses"]) s += st.value("message", "") + "\n";
  return s;
}

const json kEngageRight =
    json::array({{{"topic", "/openmaster/control"}, {"cmd", "engage"}, {"side", "right"}}});

TEST(LiveUiAccess, CrossOriginClientIsRefusedAtTheUpgradeAndNoCommandTakesEffect) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  Session s(loopback(), "xorigin");
  // Another site's page in the operator's browser: it sends that site's Origin. Even holding the
  // token (it would not) it is refused before any protocol message.
  const std::string url = s.ui->page_url();
  const std::string ws = "ws://" + s.hostport() + "/" + url.substr(url.find('?'));
  const ClientRun c = foxglove_client(
      ws, json::array({{{"topic", "/openmaster/control"}, {"cmd", "estop"}, {"side", "both"}}}),
      "OM_ORIGIN=http://attacker.example OM_FORCE_PUBLISH=1");
  EXPECT_NE(c.exit_code, 0) << c.output;
  EXPECT_NE(c.output.find("403"), std::string::npos) << c.output;
  ASSERT_FALSE(c.out.is_discarded()) << c.output;
  EXPECT_TRUE(c.out["serverInfo"].is_null()) << "a protocol message reached the client";
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(s.polled().empty()) << "a command reached the control side";
  const LiveServerStats st = s.ui->server().stats();
  EXPECT_EQ(refused(st.access, LiveRefusal::kOrigin), 1u);
  EXPECT_EQ(st.access.accepted, 0u);
  EXPECT_EQ(st.connections, 0u);
  const auto recs = s.take_records();
  ASSERT_EQ(recs.size(), 1u) << s.raw_records;
  EXPECT_EQ(recs[0]["event"], "upgrade");
  EXPECT_EQ(recs[0]["reason"], "origin");
  EXPECT_EQ(recs[0]["accepted"], false);
  EXPECT_NE(recs[0]["detail"].get<std::string>().find("attacker.example"), std::string::npos);
  EXPECT_EQ(s.raw_records.find(url.substr(url.find('=') + 1)), std::string::npos)
      << "the token was recorded";
  EXPECT_EQ(s.ui->access_json()["refused"]["origin"], 1);
}

TEST(LiveUiAccess, WrongHostIsRefusedForThePageAndTheUpgrade) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  Session s(loopback(), "host");
  // A DNS-rebinding page reaches 127.0.0.1 under the attacker's name: its requests carry that
  // name as Host (OM_HOST_HEADER stands in for the rebound resolver; the page's own requests
  // are in live_server_test's ServesPageAndModelsAndRefusesEscapes).
  const std::string port = std::to_string(s.ui->server().port());
  const ClientRun ok = foxglove_client("ws://" + s.hostport() + "/", json::array(),
                                       "OM_HOST_HEADER=localhost:" + port);
  expect_read_every_channel(ok, s.channels);  // localhost is this server
  const ClientRun bad = foxglove_client("ws://" + s.hostport() + "/", json::array(),
                                        "OM_HOST_HEADER=rebind.attacker.example:" + port);
  EXPECT_NE(bad.exit_code, 0) << bad.output;
  EXPECT_NE(bad.output.find("403"), std::string::npos) << bad.output;
  EXPECT_EQ(refused(s.ui->server().stats().access, LiveRefusal::kHost), 1u);
  const auto recs = s.take_records();
  ASSERT_EQ(recs.size(), 1u) << s.raw_records;
  EXPECT_EQ(recs[0]["reason"], "host");
  EXPECT_EQ(recs[0]["event"], "upgrade");
}

TEST(LiveUiAccess, SameOriginClientWithoutTheTokenViewsButItsEngageIsRefusedAndRecorded) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  Session s(loopback(), "notoken");
  const ClientRun c = foxglove_client("ws://" + s.hostport() + "/", kEngageRight,
                                      "OM_ORIGIN=http://" + s.hostport() + " OM_FORCE_PUBLISH=1");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  expect_read_every_channel(c, s.channels);
  EXPECT_FALSE(offered_publish(c));
  EXPECT_EQ(c.out["serverInfo"]["metadata"]["access"], "view");
  EXPECT_NE(statuses(c).find("no valid session token"), std::string::npos) << statuses(c);
  EXPECT_TRUE(s.polled().empty()) << "the engage reached the control side";
  const LiveServerStats st = s.ui->server().stats();
  EXPECT_EQ(refused(st.access, LiveRefusal::kToken), 1u);
  EXPECT_EQ(st.access.accepted, 0u);
  EXPECT_EQ(s.ui->stats().refused, 1u);
  const auto recs = s.take_records();
  ASSERT_EQ(recs.size(), 1u) << s.raw_records;
  EXPECT_EQ(recs[0]["event"], "command");
  EXPECT_EQ(recs[0]["topic"], "/openmaster/control");
  EXPECT_EQ(recs[0]["cmd"], "engage");
  EXPECT_EQ(recs[0]["side"], "right");
  EXPECT_EQ(recs[0]["accepted"], false);
  EXPECT_EQ(recs[0]["reason"], "token");
  EXPECT_GT(recs[0]["client"].get<int>(), 0);
  // A wrong token is no token.
  const ClientRun w =
      foxglove_client("ws://" + s.hostport() + "/?token=" + token_hex(make_live_token()),
                      kEngageRight, "OM_FORCE_PUBLISH=1");
  EXPECT_FALSE(offered_publish(w));
  EXPECT_TRUE(s.polled().empty());
  EXPECT_EQ(refused(s.ui->server().stats().access, LiveRefusal::kToken), 2u);
}

TEST(LiveUiAccess, TokenHolderCommandsAndEveryCommandIsCountedAndRecorded) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  Session s(loopback(), "token");
  const std::string url = s.ui->page_url();
  ASSERT_NE(url.find("/?token="), std::string::npos) << url;
  const std::string hex = url.substr(url.find('=') + 1);
  const json commands = json::array({
      {{"topic", "/openmaster/control"}, {"cmd", "engage"}, {"side", "right"}},
      {{"topic", "/openmaster/control"}, {"cmd", "release"}, {"side", "right"}},
      {{"topic", "/openmaster/control"}, {"cmd", "estop"}, {"side", "both"}},
      {{"topic", "/openmaster/control"}, {"cmd", "fly"}, {"side", "right"}},  // validation
      {{"topic", "/openmaster/control"},
       {"cmd", "scale"},
       {"side", "left"},
       {"value", 0.3}},  // not applied by this side
  });
  const ClientRun c = foxglove_client("ws://" + s.hostport() + "/?token=" + hex, commands,
                                      "OM_ORIGIN=http://" + s.hostport());
  ASSERT_EQ(c.exit_code, 0) << c.output;
  expect_read_every_channel(c, s.channels);
  EXPECT_TRUE(offered_publish(c));
  const auto cmds = s.polled();
  ASSERT_EQ(cmds.size(), 3u);
  EXPECT_EQ(cmds[0].kind, LiveCommandKind::kEngage);
  EXPECT_EQ(cmds[0].side, LiveSide::kRight);
  EXPECT_EQ(cmds[1].kind, LiveCommandKind::kRelease);
  EXPECT_EQ(cmds[2].kind, LiveCommandKind::kEstop);
  EXPECT_EQ(cmds[2].side, LiveSide::kBoth);
  const json a = s.ui->access_json();
  EXPECT_EQ(a["accepted"], 3);
  EXPECT_EQ(a["refused"]["validation"], 1);
  EXPECT_EQ(a["refused"]["not_applied"], 1);
  EXPECT_EQ(a["url"].get<std::string>().find(hex), std::string::npos) << "token in summary";
  const auto recs = s.take_records();
  ASSERT_EQ(recs.size(), 5u) << s.raw_records;
  const char* reasons[] = {"accepted", "accepted", "accepted", "validation", "not_applied"};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(recs[i]["reason"], reasons[i]) << i;
    EXPECT_EQ(recs[i]["cmd"], commands[i]["cmd"]) << i;
    EXPECT_EQ(recs[i]["client"], recs[0]["client"]) << i;
  }
  EXPECT_EQ(s.raw_records.find(hex), std::string::npos) << "the token was recorded";
  EXPECT_NE(statuses(c).find("not applied by openmaster test"), std::string::npos) << statuses(c);
}

TEST(LiveUiAccess, RateLimitRefusesAFloodAboveTheLimit) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  LiveUiOptions o = loopback();
  o.rate_limit = {.rate_hz = 100.0, .burst = 100.0};
  Session s(o, "rate");
  json flood = json::array();
  for (int i = 0; i < 300; ++i) {
    flood.push_back({{"topic", "/openmaster/hands_on"},
                     {"cmd", "hand"},
                     {"side", "right"},
                     {"dx", 0.0001},
                     {"grasp", 0.5}});
  }
  const std::string url = s.ui->page_url();
  const ClientRun c =
      foxglove_client("ws://" + s.hostport() + "/" + url.substr(url.find('?')), flood, "");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  const LiveServerStats st = s.ui->server().stats();
  const uint64_t rate = refused(st.access, LiveRefusal::kRate);
  std::printf("flood of 300 hands-on messages at once: %llu accepted, %llu refused (rate)\n",
              static_cast<unsigned long long>(st.access.accepted),
              static_cast<unsigned long long>(rate));
  // The burst, plus what 100/s refilled while the flood arrived (well under a second).
  EXPECT_GE(st.access.accepted, 100u);
  EXPECT_LE(st.access.accepted, 150u);
  EXPECT_EQ(st.access.accepted + rate, 300u);
  EXPECT_EQ(s.polled().size(), st.access.accepted);
  EXPECT_NE(statuses(c).find("commands/s"), std::string::npos) << statuses(c);
  std::size_t rate_records = 0;
  for (const auto& r : s.take_records()) rate_records += r["reason"] == "rate" ? 1 : 0;
  EXPECT_EQ(rate_records, rate);
}

TEST(LiveUiAccess, ReadOnlySessionOffersNoClientPublishAndRefusesPublications) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  LiveUiOptions o = loopback();
  o.read_only = true;
  Session s(o, "ro");
  EXPECT_TRUE(s.ui->read_only());
  EXPECT_EQ(s.ui->page_url().find("token"), std::string::npos);
  const ClientRun c =
      foxglove_client("ws://" + s.hostport() + "/", kEngageRight, "OM_FORCE_PUBLISH=1");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  expect_read_every_channel(c, s.channels);
  EXPECT_FALSE(offered_publish(c));
  EXPECT_TRUE(s.polled().empty());
  EXPECT_EQ(refused(s.ui->server().stats().access, LiveRefusal::kReadOnly), 1u);
  EXPECT_NE(statuses(c).find("view only"), std::string::npos) << statuses(c);
}

TEST(LiveUiAccess, FixedTokenFromAFile) {
  const fs::path f = fs::temp_directory_path() / ("om_token_file_" + std::to_string(::getpid()));
  const std::string hex = token_hex(make_live_token());
  std::ofstream(f) << hex << "\n";
  LiveUiOptions o = loopback();
  o.token_file = f.string();
  {
    LiveUi ui(o, OPENMASTER_SOURCE_DIR, "t");
    ui.start();
    EXPECT_NE(ui.page_url().find("?token=" + hex), std::string::npos) << ui.page_url();
  }
  std::ofstream(f) << "not a token\n";
  try {
    LiveUi ui(o, OPENMASTER_SOURCE_DIR, "t");
    ADD_FAILURE() << "a bad token file was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
  }
  fs::remove(f);
}

// ---------------------------------------------------------------------------------------------
// Remote means TLS. "Remote" is what --allow-remote says: the switch requires TLS whatever the
// address, so the test serves 127.0.0.2 (another loopback address) as a remote session would.

TEST(LiveUiRemote, PlainRemoteServingIsRefusedSayingWhy) {
  LiveUiOptions o;
  o.listen = "127.0.0.2:0";
  o.allow_remote = true;
  try {
    LiveUi ui(o, OPENMASTER_SOURCE_DIR, "t");
    ADD_FAILURE() << "--allow-remote without TLS was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("--ui-cert"), std::string::npos) << what;
    EXPECT_NE(what.find("clear text"), std::string::npos) << what;
  }
  LiveServerConfig c;
  c.address = "0.0.0.0";
  c.port = 0;
  c.allow_remote = true;
  LiveServer server(record::SchemaCatalogue::standard(), c);
  EXPECT_THROW(server.start(), std::invalid_argument);
  EXPECT_FALSE(server.running());
}

TEST(LiveUiRemote, RemoteSessionOverTlsWithATestCertificateWorks) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  const fs::path dir = fs::temp_directory_path() / ("om_live_tls_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string cert = (dir / "cert.pem").string();
  const std::string key = (dir / "key.pem").string();
  const auto gen = live_test::run_command(
      "openssl req -x509 -newkey rsa:2048 -nodes -keyout '" + key + "' -out '" + cert +
      "' -days 2 -subj /CN=127.0.0.2 -addext subjectAltName=IP:127.0.0.2");
  ASSERT_EQ(gen.exit_code, 0) << gen.output;
  LiveUiOptions o;
  o.listen = "127.0.0.2:0";
  o.allow_remote = true;
  o.tls_cert = cert;
  o.tls_key = key;
  {
    LiveUiOptions wrong = o;
    wrong.tls_key = cert;  // not a key
    LiveUi ui(wrong, OPENMASTER_SOURCE_DIR, "t");
    EXPECT_THROW(ui.start(), std::invalid_argument);
  }
  Session s(o, "tls");
  EXPECT_TRUE(s.ui->server().tls());
  const std::string url = s.ui->page_url();
  ASSERT_EQ(url.rfind("https://127.0.0.2:", 0), 0u) << url;
  const std::string wss = "wss://" + s.hostport() + "/" + url.substr(url.find('?'));
  // The client verifies the server's certificate against the test's own (as its CA).
  const ClientRun c = foxglove_client(wss, kEngageRight, "NODE_EXTRA_CA_CERTS='" + cert + "'");
  ASSERT_EQ(c.exit_code, 0) << c.output;
  expect_read_every_channel(c, s.channels);
  EXPECT_TRUE(offered_publish(c));
  const auto cmds = s.polled();
  ASSERT_EQ(cmds.size(), 1u);
  EXPECT_EQ(cmds[0].kind, LiveCommandKind::kEngage);
  // Clear text to the TLS port gets nothing.
  const ClientRun plain =
      foxglove_client("ws://" + s.hostport() + "/" + url.substr(url.find('?')), kEngageRight, "");
  EXPECT_NE(plain.exit_code, 0) << plain.output;
  EXPECT_TRUE(plain.out.is_discarded() || plain.out["serverInfo"].is_null()) << plain.output;
  EXPECT_TRUE(s.polled().empty());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace openmaster::live
