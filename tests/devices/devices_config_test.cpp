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

}  // namespace
}  // namespace openmaster::devices
