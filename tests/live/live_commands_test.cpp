// The page's JSON commands parse into values, and everything else is refused with a reason.
#include <gtest/gtest.h>

#include <string>

#include "live/live_commands.hpp"

namespace openmaster::live {
namespace {

LiveCommandResult parse(std::string_view topic, const std::string& json) {
  return parse_live_command(
      topic, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(json.data()), json.size()));
}

TEST(LiveCommands, ControlCommands) {
  auto r = parse(kLiveControlTopic, R"({"cmd":"engage","side":"right"})");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.command.kind, LiveCommandKind::kEngage);
  EXPECT_EQ(r.command.side, LiveSide::kRight);
  r = parse(kLiveControlTopic, R"({"cmd":"release","side":"right"})");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.command.kind, LiveCommandKind::kRelease);
  r = parse(kLiveControlTopic, R"({"cmd":"disable","side":"left"})");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.command.kind, LiveCommandKind::kDisable);
  EXPECT_EQ(r.command.side, LiveSide::kLeft);
  r = parse(kLiveControlTopic, R"({"cmd":"estop","side":"both"})");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.command.kind, LiveCommandKind::kEstop);
  EXPECT_EQ(r.command.side, LiveSide::kBoth);
  r = parse(kLiveControlTopic, R"({"cmd":"scale","side":"right","value":0.25})");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.command.kind, LiveCommandKind::kScale);
  EXPECT_DOUBLE_EQ(r.command.value, 0.25);
}

TEST(LiveCommands, HandCommand) {
  const auto r =
      parse(kLiveHandsOnTopic, R"({"cmd":"hand","side":"left","dx":0.001,"dy":-0.002,"dz":0.0005,)"
                               R"("twist":-1,"yaw":0.5,"grasp":0.4,"clutch":true})");
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.command.kind, LiveCommandKind::kHand);
  EXPECT_EQ(r.command.side, LiveSide::kLeft);
  EXPECT_DOUBLE_EQ(r.command.dx_m, 0.001);
  EXPECT_DOUBLE_EQ(r.command.dy_m, -0.002);
  EXPECT_DOUBLE_EQ(r.command.dz_m, 0.0005);
  EXPECT_DOUBLE_EQ(r.command.twist, -1.0);
  EXPECT_DOUBLE_EQ(r.command.yaw, 0.5);
  EXPECT_DOUBLE_EQ(r.command.grasp, 0.4);
  EXPECT_TRUE(r.command.clutch);
}

TEST(LiveCommands, RefusalsNameTheProblem) {
  struct Case {
    std::string_view topic;
    const char* json;
    const char* expect;
  };
  const Case cases[] = {
      {kLiveControlTopic, "not json", "not a JSON object"},
      {kLiveControlTopic, R"({"side":"right"})", "'cmd'"},
      {kLiveControlTopic, R"({"cmd":"launch","side":"right"})", "unknown cmd"},
      {kLiveControlTopic, R"({"cmd":"engage","side":"middle"})", "'side'"},
      {kLiveControlTopic, R"({"cmd":"scale","side":"right"})", "needs 'value'"},
      {kLiveControlTopic, R"({"cmd":"scale","side":"right","value":1.5})", "outside (0, 1]"},
      {kLiveControlTopic, R"({"cmd":"scale","side":"right","value":"x"})", "must be a number"},
      {kLiveControlTopic, R"({"cmd":"hand","side":"right"})", "unknown cmd"},
      {kLiveHandsOnTopic, R"({"cmd":"engage","side":"right"})", "expected cmd 'hand'"},
      {kLiveHandsOnTopic, R"({"cmd":"hand","side":"both"})", "'side'"},
      {kLiveHandsOnTopic, R"({"cmd":"hand","side":"right","dx":0.2})", "0.05 m"},
      {kLiveHandsOnTopic, R"({"cmd":"hand","side":"right","grasp":2})", "'grasp'"},
      {kLiveHandsOnTopic, R"({"cmd":"hand","side":"right","twist":3})", "'twist'"},
      {kLiveHandsOnTopic, R"({"cmd":"hand","side":"right","yaw":-1.5})", "'yaw'"},
      {kLiveHandsOnTopic, R"({"cmd":"hand","side":"right","clutch":1})", "'clutch'"},
      {"/other", R"({"cmd":"estop","side":"both"})", "carries no commands"},
  };
  for (const auto& c : cases) {
    const auto r = parse(c.topic, c.json);
    EXPECT_FALSE(r.ok) << c.json;
    EXPECT_NE(r.error.find(c.expect), std::string::npos) << c.json << " -> " << r.error;
  }
}

}  // namespace
}  // namespace openmaster::live
