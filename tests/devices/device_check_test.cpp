#include <gtest/gtest.h>

#include <string>

#include "core/config.hpp"
#include "devices/device_check.hpp"

namespace openmaster::devices {
namespace {

DevicesConfig emulated() {
  return core::load_file<DevicesConfig>(std::string(OPENMASTER_SOURCE_DIR) +
                                        "/config/devices_emulated.yaml");
}

TEST(DeviceCheck, EveryEmulatedDevicePasses) {
  CheckOptions o;
  o.measure_s = 0.2;
  const auto rows = check_devices(emulated(), o);
  ASSERT_EQ(rows.size(), 2U * 5U);  // per hand: arm, 2 wrist axes, grasp, pedal
  for (const auto& r : rows) EXPECT_TRUE(r.pass) << r.device << ": " << r.details;
  const std::string table = format_check_table(rows);
  EXPECT_NE(table.find("10/10 devices pass"), std::string::npos) << table;
  EXPECT_NE(table.find("S-V1.8-8"), std::string::npos) << table;
}

TEST(DeviceCheck, AStoppedEmulatorIsNamedAsFailing) {
  DevicesConfig c = emulated();
  c.hands.resize(1);
  CheckOptions o;
  o.measure_s = 0.2;
  o.stop = {"wrist_right_q8", "piper_right"};
  const auto rows = check_devices(c, o);
  int failed = 0;
  for (const auto& r : rows) {
    const bool should_fail = r.device == "wrist_right_q8" || r.device == "piper_right";
    EXPECT_EQ(r.pass, !should_fail) << r.device << ": " << r.details;
    failed += r.pass ? 0 : 1;
  }
  EXPECT_EQ(failed, 2);
  const std::string table = format_check_table(rows);
  EXPECT_NE(table.find("missing or failing: piper_right wrist_right_q8"), std::string::npos)
      << table;
  EXPECT_NE(table.find("0x4AF"), std::string::npos) << table;
}

}  // namespace
}  // namespace openmaster::devices
