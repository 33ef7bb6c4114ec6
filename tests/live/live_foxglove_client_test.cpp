// An independent Foxglove WebSocket client (@foxglove/ws-protocol in Node, with the `ws`
// package) against a recording replayed into the live server (the same path as
// `openmaster replay SESSION.mcap --ui`): it connects with each subprotocol name, subscribes to
// every channel, decodes the CDR messages with the advertised ros2msg schemas
// (@foxglove/rosmsg + @foxglove/rosmsg2-serialization), and publishes one JSON control message
// that must reach the server's client-message callback. The decoded values must be the ones the
// test wrote. With the session token in its URL the client is offered clientPublish and its
// command arrives; without it, it reads every channel just the same, is not offered clientPublish
// and publishes nothing.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "live/live_replay.hpp"
#include "live/live_server.hpp"
#include "live_fixture_test.hpp"

namespace openmaster::live {
using namespace ::openmaster::record;  // the recording side of the live view
namespace {

using nlohmann::json;

class LiveFoxgloveClient : public ::testing::TestWithParam<std::tuple<std::string, bool>> {};

TEST_P(LiveFoxgloveClient, SubscribesAndDecodesEveryChannelWithTheAdvertisedSchema) {
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());  // node and the npm tools, or fail
  const std::string proto = std::get<0>(GetParam());
  const bool with_token = std::get<1>(GetParam());
  const auto file = std::filesystem::temp_directory_path() /
                    ("om_live_client_" + std::to_string(::getpid()) + "_" +
                     std::to_string(proto.size()) + (with_token ? "t" : "") + ".mcap");
  const int n_channels = live_test::write_session(file);

  McapReader reader;
  ASSERT_TRUE(reader.open(file).ok());
  LiveServerConfig cfg;
  cfg.port = 0;
  cfg.token = make_live_token();
  LiveServer server(SchemaCatalogue::standard(), cfg);
  const auto map = advertise_recording(reader, server);
  ASSERT_EQ(static_cast<int>(map.size()), n_channels);
  std::mutex m;
  std::vector<std::string> received;  // "topic|encoding|payload"
  server.set_client_message_handler([&](const LiveClientMessage& msg) {
    std::lock_guard lock(m);
    received.push_back(
        std::string(msg.topic) + "|" + std::string(msg.encoding) + "|" +
        std::string(reinterpret_cast<const char*>(msg.payload.data()), msg.payload.size()));
  });
  server.start();
  std::atomic<bool> stop{false};
  LiveReplayOptions opt;
  opt.speed = 2.0;  // 1.5 s recording in 0.75 s per pass
  opt.loop = true;
  std::thread replay([&] { (void)replay_recording(reader, server, map, opt, stop); });

  const auto r =
      live_test::run_command("node '" + (live_test::kLiveJsDir / "foxglove_client.mjs").string() +
                             "' 'ws://127.0.0.1:" + std::to_string(server.port()) + "/" +
                             (with_token ? "?token=" + token_hex(*cfg.token) : std::string()) +
                             "' " + proto + " 100 15000");
  stop = true;
  replay.join();
  const LiveServerStats st = server.stats();
  server.stop();
  std::filesystem::remove(file);

  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto line = r.output.substr(r.output.rfind('{', r.output.find("\"subprotocol\"")));
  const json out = json::parse(line, nullptr, false);
  ASSERT_FALSE(out.is_discarded()) << r.output;
  EXPECT_EQ(out["subprotocol"], proto);
  EXPECT_EQ(out["serverInfo"]["name"], "openmaster");
  ASSERT_EQ(out["channels"].size(), static_cast<std::size_t>(n_channels));

  const auto& topics = out["topics"];
  for (const char* side : {"right", "left"}) {
    const int s = std::string(side) == "right" ? 0 : 1;
    for (const auto* spec : {&session::kLeaderJoints, &session::kFollowerJoints,
                             &session::kFollowerState, &session::kWrist, &session::kGrasp}) {
      const std::string topic = session::topic(side, *spec);
      ASSERT_TRUE(topics.contains(topic)) << topic;
      const auto& t = topics[topic];
      EXPECT_GE(t["count"].get<int>(), 100) << topic;
      EXPECT_TRUE(t["errors"].empty()) << topic << ": " << t["errors"].dump();
      EXPECT_TRUE(t["monotonic"].get<bool>()) << topic;
    }
    // Decoded values against what was written: the log time gives the sample index.
    auto index_of = [](const json& sample) {
      const auto t = sample["time"].get<double>();
      const double k = (t - static_cast<double>(live_test::kStartNs)) /
                       static_cast<double>(live_test::kPeriodNs);
      return static_cast<int>(std::llround(k)) % live_test::kSamples;
    };
    {
      const auto& last = topics[session::topic(side, session::kLeaderJoints)]["last"];
      const int k = index_of(last);
      ASSERT_LT(k, live_test::kSamples);
      const auto& pos = last["msg"]["position"];
      ASSERT_EQ(pos.size(), 8u);
      for (int j = 0; j < 8; ++j) {
        EXPECT_NEAR(pos[j].get<double>(), live_test::leader_q(k, j, s), 1e-12) << side << j;
      }
      EXPECT_EQ(last["msg"]["name"][7], "joint8");
    }
    {
      const auto& last = topics[session::topic(side, session::kFollowerState)]["last"];
      const int k = index_of(last);
      ASSERT_LT(k, live_test::kSamples);
      EXPECT_EQ(last["msg"]["seq"].get<int>(), k);
      EXPECT_EQ(last["msg"]["side"].get<int>(), s);
      const auto tip = live_test::tip(k, s);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(last["msg"]["tip"][i].get<double>(), tip[i], 1e-12);
      }
      EXPECT_NEAR(last["msg"]["target"][2].get<double>(), tip[2] + 0.001, 1e-12);
      EXPECT_EQ(last["msg"]["state"].get<int>(), k < live_test::kSamples / 2 ? 1 : 2);
    }
    {
      const auto& last = topics[session::topic(side, session::kGrasp)]["last"];
      const int k = index_of(last);
      EXPECT_NEAR(last["msg"]["grasp"].get<double>(), static_cast<double>(k) / live_test::kSamples,
                  1e-12);
      const auto& wrist = topics[session::topic(side, session::kWrist)]["last"]["msg"];
      EXPECT_NEAR(wrist["current_command"][0].get<double>(), 0.1 * s + 0.2, 1e-12);
    }
  }

  const auto& caps = out["serverInfo"]["capabilities"];
  const bool offered = std::find(caps.begin(), caps.end(), "clientPublish") != caps.end();
  EXPECT_EQ(offered, with_token) << out["serverInfo"].dump();
  if (!with_token) {
    std::lock_guard lock(m);
    EXPECT_TRUE(received.empty());
    EXPECT_EQ(st.client_messages, 0u);
    EXPECT_EQ(st.dropped_producer, 0u);
    return;
  }
  // The client's JSON publish on its own advertised channel reached the callback.
  {
    std::lock_guard lock(m);
    ASSERT_EQ(received.size(), 1u);
    const auto bar = received[0].find('|', received[0].find('|') + 1);
    EXPECT_EQ(received[0].substr(0, bar), "/openmaster/control|json");
    const json cmd = json::parse(received[0].substr(bar + 1));
    EXPECT_EQ(cmd["cmd"], "engage");
    EXPECT_EQ(cmd["side"], "right");
    EXPECT_EQ(cmd["from"], proto);
  }
  EXPECT_EQ(st.client_messages, 1u);
  EXPECT_EQ(st.dropped_producer, 0u);
}

INSTANTIATE_TEST_SUITE_P(BothSubprotocolsWithAndWithoutToken, LiveFoxgloveClient,
                         ::testing::Combine(::testing::Values("foxglove.sdk.v1",
                                                              "foxglove.websocket.v1"),
                                            ::testing::Bool()),
                         [](const auto& param_info) {
                           return std::string(std::get<0>(param_info.param) == "foxglove.sdk.v1"
                                                  ? "sdk_v1"
                                                  : "websocket_v1") +
                                  (std::get<1>(param_info.param) ? "_token" : "_view");
                         });

}  // namespace
}  // namespace openmaster::live
