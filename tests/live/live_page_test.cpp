// Browser test of the live page (Playwright with Debian's Chromium, headless) against a recording
// replayed into the live server — the path of `openmaster replay SESSION.mcap --ui`: the page
// loads without network, draws the scene (canvas not blank, both console arms' colours present),
// joint angles shown by the page change between two moments and equal recorded values, and a
// click on "Engage right" arrives at the server's client-message callback as the JSON command.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "live/live_replay.hpp"
#include "live/live_server.hpp"
#include "live_fixture_test.hpp"

namespace openmaster::live {
using namespace ::openmaster::record;  // the recording side of the live view
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::vector<double> numbers(const json& v) {
  std::vector<double> out;
  std::stringstream ss(v.get<std::string>());
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::stod(item));
  return out;
}

TEST(LivePage, DrawsBothArmsFollowsTheStreamAndSendsControls) {
  // Chromium, node and the npm tools, and the page the build made: a missing one fails the
  // test naming it (support/test_tools.hpp).
  OPENMASTER_REQUIRE_TOOL(test_tools::need_chromium());
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());
  std::string page;
  OPENMASTER_REQUIRE_TOOL(test_tools::need_built_page(page));

  const auto file =
      fs::temp_directory_path() / ("om_live_page_" + std::to_string(::getpid()) + ".mcap");
  live_test::write_session(file);
  McapReader reader;
  ASSERT_TRUE(reader.open(file).ok());
  LiveServerConfig cfg;
  cfg.port = 0;
  cfg.static_dir = page;
  cfg.models_dir = (fs::path(OPENMASTER_SOURCE_DIR) / "models").string();
  cfg.token = make_live_token();
  LiveServer server(SchemaCatalogue::standard(), cfg);
  const auto map = advertise_recording(reader, server);
  std::mutex m;
  std::vector<std::string> commands;
  server.set_client_message_handler([&](const LiveClientMessage& msg) {
    std::lock_guard lock(m);
    commands.push_back(
        std::string(msg.topic) + " " +
        std::string(reinterpret_cast<const char*>(msg.payload.data()), msg.payload.size()));
  });
  server.start();
  std::atomic<bool> stop{false};
  LiveReplayOptions opt;
  opt.loop = true;
  std::thread replay([&] { (void)replay_recording(reader, server, map, opt, stop); });

  const fs::path shot = fs::path(OPENMASTER_BINARY_DIR) / "live_page_test.png";
  const auto r =
      live_test::run_command("node '" + (live_test::kLiveJsDir / "page_check.mjs").string() +
                             "' 'http://127.0.0.1:" + std::to_string(server.port()) +
                             "/?token=" + token_hex(*cfg.token) + "' '" + shot.string() + "'");
  stop = true;
  replay.join();
  server.stop();
  fs::remove(file);

  const auto brace = r.output.rfind("{\"errors\"");
  ASSERT_NE(brace, std::string::npos) << r.output;
  const json out = json::parse(r.output.substr(brace), nullptr, false);
  ASSERT_FALSE(out.is_discarded()) << r.output;
  ASSERT_EQ(r.exit_code, 0) << out.dump(1);
  EXPECT_TRUE(out["external"].empty()) << "the page fetched from the network: " << out["external"];
  for (const auto& e : out["errors"]) ADD_FAILURE() << "page error: " << e;

  // The scene: not blank, both console arms' colours drawn, many meshes.
  const auto& scene = out["scene"];
  std::printf(
      "page: %s meshes, canvas %dx%d, luminance variance %.1f, right-arm pixels %d, "
      "left-arm pixels %d, %s messages; screenshot %s\n",
      out["second"]["meshes"].get<std::string>().c_str(), scene["width"].get<int>(),
      scene["height"].get<int>(), scene["variance"].get<double>(), scene["blue"].get<int>(),
      scene["orange"].get<int>(), out["second"]["messages"].get<std::string>().c_str(),
      shot.c_str());
  EXPECT_GT(scene["variance"].get<double>(), 50.0);
  EXPECT_GT(scene["blue"].get<int>(), 300);
  EXPECT_GT(scene["orange"].get<int>(), 300);
  EXPECT_GE(std::stoi(out["second"]["meshes"].get<std::string>()), 30);
  EXPECT_EQ(out["second"]["channels"], "10");

  // Joint angles move between two moments, and are values of the recording.
  const auto q1 = numbers(out["first"]["leaderQRight"]);
  const auto q2 = numbers(out["second"]["leaderQRight"]);
  ASSERT_EQ(q1.size(), 8u);
  ASSERT_EQ(q2.size(), 8u);
  double moved = 0.0;
  for (int j = 0; j < 8; ++j) moved = std::max(moved, std::abs(q2[j] - q1[j]));
  EXPECT_GT(moved, 1e-3);
  bool matches = false;  // some sample k reproduces every shown joint (4 decimals shown)
  for (int k = 0; k < live_test::kSamples && !matches; ++k) {
    matches = true;
    for (int j = 0; j < 8; ++j) {
      matches = matches && std::abs(live_test::leader_q(k, j, 0) - q2[j]) < 6e-5;
    }
  }
  EXPECT_TRUE(matches) << out["second"]["leaderQRight"];
  EXPECT_EQ(numbers(out["second"]["followerQRight"]).size(), 7u);

  // The engage button's command reached the server.
  std::lock_guard lock(m);
  bool engaged = false;
  for (const auto& c : commands) {
    if (c.rfind("/openmaster/control ", 0) != 0) continue;
    const json cmd = json::parse(c.substr(c.find(' ') + 1), nullptr, false);
    engaged = engaged || (cmd["cmd"] == "engage" && cmd["side"] == "right");
  }
  EXPECT_TRUE(engaged) << commands.size() << " client messages";
}

}  // namespace
}  // namespace openmaster::live
