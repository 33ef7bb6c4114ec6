// `openmaster replay SESSION.mcap --ui 127.0.0.1:0` end to end: the CLI serves a recording the
// test wrote, and the independent Foxglove client (tests/live/live_js) decodes every channel.
// Needs the `openmaster` executable of this build (OPENMASTER_EXE; a failure when it is missing).

#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <string>

#include "live_fixture_test.hpp"

namespace openmaster::live {
using namespace ::openmaster::record;  // the recording side of the live view
namespace {

namespace fs = std::filesystem;

TEST(LiveReplayCli, ServesARecordingToAFoxgloveClient) {
  const fs::path exe = OPENMASTER_EXE;
  ASSERT_TRUE(fs::is_regular_file(exe)) << exe << " not built";
  OPENMASTER_REQUIRE_TOOL(live_test::prepare_live_js());  // node and the npm tools, or fail
  const auto file =
      fs::temp_directory_path() / ("om_live_cli_" + std::to_string(::getpid()) + ".mcap");
  live_test::write_session(file);

  // Refuses a non-loopback address without --allow-remote, with the reason.
  const auto refused = live_test::run_command(exe.string() + " replay '" + file.string() +
                                              "' --ui 0.0.0.0:0 --duration 1");
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.output.find("not a loopback address"), std::string::npos) << refused.output;

  FILE* p = ::popen((exe.string() + " replay '" + file.string() +
                     "' --ui 127.0.0.1:0 --loop --speed 2 --duration 8 2>&1")
                        .c_str(),
                    "r");
  ASSERT_NE(p, nullptr);
  std::array<char, 4096> line{};
  ASSERT_NE(std::fgets(line.data(), static_cast<int>(line.size()), p), nullptr);
  const std::string first = line.data();
  const std::string ws_prefix = "ws://127.0.0.1:";
  const auto at = first.find(ws_prefix);
  ASSERT_NE(at, std::string::npos) << first;
  const auto from = at + ws_prefix.size();
  const std::string port = first.substr(from, first.find('/', from) - from);
  ASSERT_FALSE(port.empty()) << first;
  const auto r =
      live_test::run_command("node '" + (live_test::kLiveJsDir / "foxglove_client.mjs").string() +
                             "' ws://127.0.0.1:" + port + " foxglove.sdk.v1 100 10000");
  std::string rest;
  while (std::fgets(line.data(), static_cast<int>(line.size()), p) != nullptr) rest += line.data();
  const int status = ::pclose(p);
  fs::remove(file);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"subprotocol\":\"foxglove.sdk.v1\""), std::string::npos) << r.output;
  for (const char* topic : {"/openmaster/right/leader/measured_js", "/openmaster/left/grasp",
                            "/openmaster/left/follower_state"}) {
    EXPECT_NE(r.output.find(std::string("\"") + topic + "\":{\"count\":"), std::string::npos)
        << topic;
  }
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << first << rest;
  EXPECT_NE(rest.find("0 dropped in the ring"), std::string::npos) << rest;
}

}  // namespace
}  // namespace openmaster::live
