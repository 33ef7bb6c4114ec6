// `openmaster console --ui` and `openmaster follower --ui`: two processes over DDS on loopback
// (their own domain and namespace, SCHED_FIFO 10 as in dds_session_test), each serving the live
// view of its own side. An independent Foxglove client (@foxglove/ws-protocol from npm, not our
// page) connects to each, subscribes to every channel, decodes the messages with the advertised
// ros2msg schemas, and publishes page commands:
//   - console: "engage right" (the operator model holds both handles with the pedals up, so
//     only the page can engage) → the right hand engages in the console's recording and the
//     follower's right adapter engages; "scale" is refused there (the adapter is not on the
//     console);
//   - follower: "estop right" → the right adapter faults with reason e-stop in the follower's
//     recording (and in the FollowerState the console receives and records); "release" is
//     refused there (the pedal is on the console).
// Also: a non-loopback --ui address is refused on both sides without --allow-remote.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../live/live_fixture_test.hpp"
#include "analysis/session_reader.hpp"
#include "app_test_support.hpp"
#include "link/messages.hpp"

namespace openmaster {
namespace {

namespace fs = std::filesystem;
using live::live_test::run_command;
using nlohmann::json;

using app_test::Proc;

// "ws://127.0.0.1:PORT/?token=HEX" out of a "live view on http://127.0.0.1:PORT/?token=HEX ..."
// line: the Foxglove client commands through the session token, as the page does.
std::string ws_url(const std::string& line) {
  const auto a = line.find("http://");
  if (a == std::string::npos) return "";
  const auto b = line.find_first_of(" \n", a);
  return "ws://" + line.substr(a + 7, b == std::string::npos ? b : b - a - 7);
}

// Runs the npm Foxglove client; its JSON summary (discarded json on failure).
json foxglove_client(const std::string& url, const std::string& subprotocol, const json& commands,
                     const std::vector<std::string>& required, std::string& output,
                     const std::string& until_true = "") {
  std::string req;
  for (const auto& t : required) req += (req.empty() ? "" : ",") + t;
  const auto r =
      run_command("node '" + (live::live_test::kLiveJsDir / "foxglove_client.mjs").string() +
                  "' '" + url + "' " + subprotocol + " 20 30000 '" + commands.dump() + "' '" + req +
                  "' '" + until_true + "'");
  output = r.output;
  // The summary is the client's last output line (a line of its own: the serverInfo inside it
  // holds {"subprotocol": …} too).
  const auto brace = r.output.rfind("\n{\"subprotocol\"");
  const std::size_t at = brace != std::string::npos                   ? brace + 1
                         : r.output.rfind("{\"subprotocol\"", 0) == 0 ? 0
                                                                      : std::string::npos;
  if (at == std::string::npos) return json::value_t::discarded;
  const std::size_t end = r.output.find('\n', at);
  return json::parse(r.output.substr(at, end == std::string::npos ? end : end - at), nullptr,
                     false);
}

// The client saw the recording's channels, decoded every required topic without errors, and got
// a status message containing `refusal`.
void expect_decoded(const json& out, const std::vector<std::string>& required,
                    const std::string& subprotocol, const std::string& refusal) {
  ASSERT_FALSE(out.is_discarded());
  EXPECT_TRUE(out["error"].is_null()) << out["error"];
  EXPECT_EQ(out["subprotocol"], subprotocol);
  EXPECT_EQ(out["channels"].size(), 22u) << "the recording's 22 channels";
  for (const auto& t : required) {
    const json& topic = out["topics"][t];
    ASSERT_TRUE(topic.is_object()) << t << " not advertised";
    EXPECT_GE(topic["count"].get<int>(), 20) << t;
    EXPECT_TRUE(topic["errors"].empty()) << t << ": " << topic["errors"];
    EXPECT_TRUE(topic["monotonic"].get<bool>()) << t;
  }
  bool refused = false;
  for (const auto& s : out["statuses"]) {
    refused = refused || s["message"].get<std::string>().find(refusal) != std::string::npos;
  }
  EXPECT_TRUE(refused) << "no status \"" << refusal << "\" in " << out["statuses"];
}

class SidesUi : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("openmaster_sidesui_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A domain and namespace of this run alone (outside the range dds_session_test uses).
    domain_ = std::to_string(221 + getpid() % 10);
    ns_ = "sidesui_" + std::to_string(getpid());
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string domain_, ns_;
};

TEST_F(SidesUi, NonLoopbackAddressIsRefusedWithoutAllowRemote) {
  for (const char* cmd : {" console --devices sim --duration 1", " follower --duration 1"}) {
    const auto r = run_command(std::string(OPENMASTER_EXE) + cmd + " --ui 0.0.0.0:0 --out '" +
                               (dir_ / "x").string() + "'");
    EXPECT_EQ(r.exit_code, 2) << cmd << ": " << r.output;
    EXPECT_NE(r.output.find("not a loopback address (add --allow-remote"), std::string::npos)
        << cmd << ": " << r.output;
  }
}

// Remote means TLS: --allow-remote without --ui-cert/--ui-key is refused on every side, saying
// why, before any device or DDS participant opens; so is a token file that holds no token.
TEST_F(SidesUi, PlainRemoteServingAndABadTokenFileAreRefused) {
  for (const char* cmd :
       {" console --devices sim --duration 1", " follower --duration 1", " sim --duration 1"}) {
    const auto r =
        run_command(std::string(OPENMASTER_EXE) + cmd + " --ui 0.0.0.0:0 --allow-remote --out '" +
                    (dir_ / "x").string() + "'");
    EXPECT_EQ(r.exit_code, 2) << cmd << ": " << r.output;
    EXPECT_NE(r.output.find("needs TLS (--ui-cert"), std::string::npos) << cmd << ": " << r.output;
    EXPECT_NE(r.output.find("clear text"), std::string::npos) << cmd << ": " << r.output;
  }
  std::ofstream(dir_ / "token") << "0123\n";
  const auto r = run_command(std::string(OPENMASTER_EXE) +
                             " follower --duration 1 --ui 127.0.0.1:0 --ui-token-file '" +
                             (dir_ / "token").string() + "' --out '" + (dir_ / "y").string() + "'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find((dir_ / "token").string() + ": expected 32 hex digits"),
            std::string::npos)
      << r.output;
}

TEST_F(SidesUi, ConsoleAndFollowerServeTheirChannelsAndApplyTheirPageCommands) {
  OPENMASTER_REQUIRE_TOOL(live::live_test::prepare_live_js());  // node and the npm tools, or fail
  // The simulated operator holds both handles still and never presses a pedal.
  const fs::path cfg = dir_ / "hold.yaml";
  { std::ofstream(cfg) << "operator:\n  script: hold\n  pedal_press_at_s: 1.0e9\n"; }
  const fs::path fdir = dir_ / "follower";
  const fs::path cdir = dir_ / "console";
  Proc follower({"follower", "--out", fdir.string(), "--duration", "90", "--ui", "127.0.0.1:0",
                 "--domain", domain_, "--namespace", ns_, "--rt-priority", "10"},
                dir_ / "follower.log");
  // The console runs until the test has seen everything happen (SIGTERM ends it cleanly, its
  // recording closed): no step races a fixed session length on a loaded machine.
  Proc console(
      {"console", "--devices",   "sim",         "--duration",    "120",         "--seed",
       "3",       "--config",    cfg.string(),  "--transport",   "dds",         "--dds-wait",
       "60",      "--ui",        "127.0.0.1:0", "--out",         cdir.string(), "--domain",
       domain_,   "--namespace", ns_,           "--rt-priority", "10"},
      dir_ / "console.log");
  const std::string furl = ws_url(follower.wait_line("live view on", 30.0));
  const std::string curl = ws_url(console.wait_line("live view on", 30.0));
  ASSERT_FALSE(furl.empty()) << follower.log();
  ASSERT_FALSE(curl.empty()) << console.log();
  ASSERT_FALSE(console.wait_line("follower matched on both hands", 60.0).empty()) << console.log();

  // Console side: engage the right hand from the page; scale is refused there.
  const std::vector<std::string> console_topics{
      "/openmaster/right/master_state",  "/openmaster/left/master_state",
      "/openmaster/right/clutch",        "/openmaster/left/clutch",
      "/openmaster/right/grasp",         "/openmaster/right/leader/measured_js",
      "/openmaster/right/follower_state"};
  std::string output;
  const json c =
      foxglove_client(curl, "foxglove.sdk.v1",
                      json::parse(R"([{"topic":"/openmaster/control","cmd":"engage","side":"right"},
                      {"topic":"/openmaster/control","cmd":"scale","side":"right","value":0.5}])"),
                      console_topics, output, "/openmaster/right/clutch:engaged");
  ASSERT_FALSE(c.is_discarded()) << output;
  expect_decoded(c, console_topics, "foxglove.sdk.v1",
                 "refused scale: not applied by openmaster console");
  const std::string engaged = follower.wait_line("hand=right state=engaged", 15.0);
  ASSERT_FALSE(engaged.empty()) << "the follower never saw the page's engage\n" << follower.log();

  // Follower side: e-stop the right adapter from the page; release is refused there.
  const std::vector<std::string> follower_topics{
      "/openmaster/right/master_state",  "/openmaster/right/timing",
      "/openmaster/right/tool_target",   "/openmaster/right/follower_state",
      "/openmaster/left/follower_state", "/openmaster/left/follower/measured_js"};
  const json f =
      foxglove_client(furl, "foxglove.websocket.v1",
                      json::parse(R"([{"topic":"/openmaster/control","cmd":"estop","side":"right"},
                      {"topic":"/openmaster/control","cmd":"release","side":"left"}])"),
                      follower_topics, output);
  ASSERT_FALSE(f.is_discarded()) << output;
  expect_decoded(f, follower_topics, "foxglove.websocket.v1",
                 "refused release: not applied by openmaster follower");
  EXPECT_FALSE(follower.wait_line("hand=right state=fault reason=e-stop", 10.0).empty())
      << follower.log();
  // What the client decoded from the console: the clutch of the engaged hand engaged, the
  // other's never.
  EXPECT_TRUE(c["topics"]["/openmaster/right/clutch"]["everTrue"].contains("engaged"));
  EXPECT_FALSE(c["topics"]["/openmaster/left/clutch"]["everTrue"].contains("engaged"));
  EXPECT_FALSE(c["topics"]["/openmaster/left/clutch"]["last"]["msg"]["engaged"].get<bool>());

  // The console receives the e-stopped FollowerState back over DDS (200 Hz): give it a second
  // of them, then end it.
  std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  console.signal(SIGTERM);
  ASSERT_EQ(console.wait_exit(60.0), 0) << console.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  follower.signal(SIGTERM);
  ASSERT_EQ(follower.wait_exit(30.0), 0) << follower.log();
  const std::string clog = console.log();
  const std::string flog = follower.log();
  std::printf("console:\n%s\nfollower:\n%s\n",
              clog.substr(clog.size() > 900 ? clog.size() - 900 : 0).c_str(),
              flog.substr(flog.size() > 900 ? flog.size() - 900 : 0).c_str());
  EXPECT_NE(clog.find("page   right: engage 1,"), std::string::npos) << clog;
  EXPECT_NE(clog.find("page   left: engage 0,"), std::string::npos) << clog;
  EXPECT_NE(flog.find("page   right: engage 0, disable 0, estop 1,"), std::string::npos) << flog;
  EXPECT_NE(clog.find("1 page commands (1 refused,"), std::string::npos) << clog;
  EXPECT_NE(flog.find("1 page commands (1 refused,"), std::string::npos) << flog;

  constexpr auto kEngaged = static_cast<uint8_t>(link::AdapterState::kEngaged);
  constexpr auto kFault = static_cast<uint8_t>(link::AdapterState::kFault);
  constexpr auto kEStop = static_cast<uint8_t>(link::HoldReason::kEStop);
  // The console's recording: the right hand engaged (only the page pressed), the left never;
  // the FollowerState it received ends in the e-stop fault.
  const analysis::SessionData cd = analysis::read_session(cdir / "session.mcap");
  ASSERT_EQ(cd.hands.size(), 2u);
  const auto& cm_r = cd.hands[0].master.engaged;
  const auto& cm_l = cd.hands[1].master.engaged;
  ASSERT_GT(cm_r.size(), 200u);  // over 1 s of the console at 200 Hz
  EXPECT_EQ(cm_r.front(), 0);
  EXPECT_NE(std::find(cm_r.begin(), cm_r.end(), 1), cm_r.end()) << "right never engaged";
  EXPECT_EQ(std::find(cm_l.begin(), cm_l.end(), 1), cm_l.end()) << "left engaged";
  ASSERT_FALSE(cd.hands[0].follower.adapter_state.empty());
  EXPECT_EQ(cd.hands[0].follower.adapter_state.back(), kFault);
  EXPECT_EQ(cd.hands[0].follower.reason.back(), kEStop);
  // The follower's recording: right engaged, then e-stopped (latched to the end); left never
  // engaged.
  const analysis::SessionData fd = analysis::read_session(fdir / "session.mcap");
  ASSERT_EQ(fd.hands.size(), 2u);
  const auto& fr = fd.hands[0].follower;
  const auto& fl = fd.hands[1].follower;
  ASSERT_GT(fr.adapter_state.size(), 200u);
  const auto first_engaged = std::find(fr.adapter_state.begin(), fr.adapter_state.end(), kEngaged);
  EXPECT_NE(first_engaged, fr.adapter_state.end());
  EXPECT_NE(std::find(first_engaged, fr.adapter_state.end(), kFault), fr.adapter_state.end());
  EXPECT_EQ(fr.adapter_state.back(), kFault);
  EXPECT_EQ(fr.reason.back(), kEStop);
  EXPECT_EQ(std::find(fl.adapter_state.begin(), fl.adapter_state.end(), kEngaged),
            fl.adapter_state.end());
}

}  // namespace
}  // namespace openmaster
