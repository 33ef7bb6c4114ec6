#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/config.hpp"
#include "devices/devices_config.hpp"

namespace openmaster::devices {
namespace {

TEST(DevicesConfig, EveryShippedFileLoadsStrictly) {
  int files = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(OPENMASTER_SOURCE_DIR) + "/config")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("devices_", 0) != 0 || e.path().extension() != ".yaml") continue;
    SCOPED_TRACE(name);
    const auto c = core::load_file<DevicesConfig>(e.path().string());
    EXPECT_NO_THROW(validate_devices_config(c));
    EXPECT_EQ(c.hands.size(), 2U);
    for (const auto& h : c.hands) {
      EXPECT_NE(h.wrist[0].motor_id, h.wrist[1].motor_id);
      for (const auto& w : h.wrist) {
        EXPECT_TRUE(w.reply_id_base == 0x140 || w.reply_id_base == 0x180);
        EXPECT_LE(w.current_limit_a, 1.5);
      }
    }
    ++files;
  }
  EXPECT_GE(files, 2);
}

TEST(DevicesConfig, DefaultsAndTypos) {
  DevicesConfig c;
  core::apply_yaml(c, "backend: emulated\nhands:\n  - side: left\n", "t.yaml");
  ASSERT_EQ(c.hands.size(), 1U);
  EXPECT_EQ(c.hands[0].side, "left");
  EXPECT_EQ(c.hands[0].wrist[1].motor_id, 4);  // per-hand defaults kept
  EXPECT_EQ(c.hands[0].arm_can.interface, "can0");
  EXPECT_EQ(c.backend, DeviceBackend::kEmulated);
  EXPECT_DOUBLE_EQ(c.hands[0].wrist[0].current_limit_a, 1.5);
  try {
    core::apply_yaml(c, "hands:\n  - arm: {torque_limt_nm: [1,1,1,1,1,1]}\n", "typo.yaml");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("torque_limt_nm"), std::string::npos) << e.what();
  }
  EXPECT_NE(core::to_yaml(DevicesConfig{}).find("reply_id_base"), std::string::npos);
}

// The whole file is refused before anything opens when the set is not one console; each refusal
// names the key and the values.
TEST(DevicesConfig, AConsoleThatCannotBeIsRefusedNamingTheKey) {
  const auto shipped = core::load_file<DevicesConfig>(std::string(OPENMASTER_SOURCE_DIR) +
                                                      "/config/devices_hardware.yaml");
  auto refused = [&](const char* what, auto edit, const char* needle) {
    DevicesConfig c = shipped;
    edit(c);
    try {
      validate_devices_config(c);
      ADD_FAILURE() << what << ": accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << what << ": " << e.what();
    }
  };
  refused(
      "three hands", [](DevicesConfig& c) { c.hands.push_back(c.hands[0]); }, "one or two");
  refused(
      "two right hands", [](DevicesConfig& c) { c.hands[1].side = "right"; },
      "hands[1].side: 'right' is also hands[0]");
  refused(
      "a side typo", [](DevicesConfig& c) { c.hands[0].side = "rigth"; }, "hands[0].side");
  refused(
      "one PiPER bus", [](DevicesConfig& c) { c.hands[1].arm_can.interface = "can0"; },
      "hands[1].arm_can.interface: 'can0' is also hands[0]'s");
  refused(
      "equal wrist IDs", [](DevicesConfig& c) { c.hands[0].wrist[1].motor_id = 2; },
      "both axes have motor_id 2");
  refused(
      "shared wrist bus with the same IDs",
      [](DevicesConfig& c) { c.hands[1].wrist_can.interface = "can1"; },
      "motor_id 2 is also on hands[0]'s wrist bus 'can1'");
  refused(
      "a wrist ID in the PiPER's range on its bus",
      [](DevicesConfig& c) {
        c.hands[0].wrist_can.interface = "can0";
        c.hands[0].wrist[0].motor_id = 26;
      },
      "ID 26 (command frame 0x15A) would clash");
  refused(
      "one grasp for both", [](DevicesConfig& c) { c.hands[1].grasp.path = c.hands[0].grasp.path; },
      "hands[1].grasp.path");
  refused(
      "one pedal, one key for both",
      [](DevicesConfig& c) {
        c.hands[1].pedal.path = c.hands[0].pedal.path;
        c.hands[0].pedal.grab = c.hands[1].pedal.grab = false;
      },
      "one pedal would clutch both hands");
  refused(
      "one node grabbed by a hand",
      [](DevicesConfig& c) {
        c.hands[1].pedal.path = c.hands[0].pedal.path;
        c.hands[1].pedal.key_code = 30;
      },
      "grab must be false on both");
  // One node with a key code per hand, nobody grabbing: a console.
  DevicesConfig c = shipped;
  c.hands[1].pedal.path = c.hands[0].pedal.path;
  c.hands[1].pedal.key_code = 30;
  c.hands[0].pedal.grab = c.hands[1].pedal.grab = false;
  EXPECT_NO_THROW(validate_devices_config(c));
  // Wrist axes on a bus of their own may use any ID.
  c.hands[0].wrist[0].motor_id = 26;
  EXPECT_NO_THROW(validate_devices_config(c));
}

}  // namespace
}  // namespace openmaster::devices
