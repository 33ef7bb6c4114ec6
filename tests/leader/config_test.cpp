#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <functional>
#include <string>

#include "core/config.hpp"
#include "leader/config.hpp"

namespace openmaster::leader {
namespace {

std::string shipped(const char* name) {
  return std::string(OPENMASTER_SOURCE_DIR) + "/config/" + name;
}

// Every key the config structs name appears in the shipped file (so each is documented there).
void expect_all_keys(const YAML::Node& full, const YAML::Node& file, const std::string& path) {
  if (!full.IsMap()) return;
  for (const auto& kv : full) {
    const std::string key = kv.first.as<std::string>();
    ASSERT_TRUE(file[key].IsDefined()) << "missing key " << path << key;
    expect_all_keys(kv.second, file[key], path + key + ".");
  }
}

TEST(LeaderConfig, ShippedFilesLoadWithTableIIIValues) {
  const LeaderConfig right = load_leader_config(shipped("leader_right.yaml"));
  const LeaderConfig left = load_leader_config(shipped("leader_left.yaml"));
  EXPECT_EQ(right.side, Side::kRight);
  EXPECT_EQ(left.side, Side::kLeft);
  const ArmVector sg_r{1.00, 1.15, 1.40, 1.78, 2.20, 2.00},
      sg_l{1.00, 1.15, 1.45, 1.80, 2.40, 1.00};
  const ArmVector tb_r{0, -0.10, -0.05, 0, -0.20, 0.05}, tb_l{0, -0.20, 0, 0.10, -0.20, -0.05};
  const ArmVector b_r{0, 0, 0, 0.01, 0, 0.03}, b_l{0, 0, 0, 0.07, 0, 0.03};
  EXPECT_EQ(right.arm.gravity_scale, sg_r);
  EXPECT_EQ(left.arm.gravity_scale, sg_l);
  EXPECT_EQ(right.arm.bias_torque_nm, tb_r);
  EXPECT_EQ(left.arm.bias_torque_nm, tb_l);
  EXPECT_EQ(right.arm.damping_nm_s_per_rad, b_r);
  EXPECT_EQ(left.arm.damping_nm_s_per_rad, b_l);
  for (const auto* c : {&right, &left}) {
    EXPECT_EQ(c->wrist.kt_nm_per_a, 0.0613);
    EXPECT_EQ(c->wrist.current_ratio, 0.631);
    EXPECT_EQ(c->wrist.current_limit_a, 1.5);
    EXPECT_EQ(c->wrist.thermal.cutoff_c, 48.0);
    EXPECT_EQ(c->wrist.axes[0].sign, -1.0);
    EXPECT_EQ(c->wrist.axes[1].sign, -1.0);
    EXPECT_EQ(c->wrist.breakaway.size(), 13U);
    EXPECT_EQ(c->arm.gravity_hold_s, 0.05);
    EXPECT_EQ(c->arm.fault_status_mask, 0x3EU);
  }
  // The files agree with the code defaults of their side (same table, same everything).
  EXPECT_EQ(core::to_yaml(right), core::to_yaml(default_leader_config(Side::kRight)));
  EXPECT_EQ(core::to_yaml(left), core::to_yaml(default_leader_config(Side::kLeft)));
}

TEST(LeaderConfig, ShippedFilesNameEveryKey) {
  for (const char* name : {"leader_right.yaml", "leader_left.yaml"}) {
    SCOPED_TRACE(name);
    const YAML::Node full = YAML::Load(core::to_yaml(default_leader_config(Side::kRight)));
    const YAML::Node file = YAML::LoadFile(shipped(name));
    expect_all_keys(full, file, "");
  }
}

TEST(LeaderConfig, StrictErrorsNameTheKey) {
  LeaderConfig c;
  try {
    core::apply_yaml(c, "arm:\n  gravity_scal: [1, 1, 1, 1, 1, 1]\n", "x.yaml");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("gravity_scal"), std::string::npos);
  }
  c = LeaderConfig{};
  c.grasp.closed_deg = -1.0;
  try {
    validate(c, "y.yaml");
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("grasp.closed_deg"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("y.yaml"), std::string::npos);
  }
  c = LeaderConfig{};
  c.wrist.breakaway[3].i_plus_a[1] = -5.0;
  EXPECT_THROW(validate(c, "z.yaml"), core::ConfigError);
}

}  // namespace
}  // namespace openmaster::leader
