#include <gtest/gtest.h>

#include <string>

#include "core/config.hpp"
#include "follower/follower_config.hpp"

namespace openmaster::follower {
namespace {

std::string error_of(const std::string& yaml) {
  FollowerConfig c;
  try {
    core::apply_yaml(c, yaml, "test.yaml");
    validate(c, "test.yaml");
  } catch (const core::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(FollowerConfig, ShippedFileHoldsTheDefaults) {
  const auto c = core::load_file<FollowerConfig>(OPENMASTER_SOURCE_DIR "/config/follower.yaml");
  validate(c, "config/follower.yaml");
  const FollowerConfig d;
  EXPECT_EQ(core::to_yaml(c), core::to_yaml(d));
  EXPECT_DOUBLE_EQ(c.adapter.scale, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(c.rcm.tau_s, 0.204);
  EXPECT_EQ(c.rcm.response, Response::kLag);
}

TEST(FollowerConfig, OverridesAndFastResponse) {
  FollowerConfig c;
  core::apply_yaml(c, "rcm: {response: fast, tau_s: 0.1}\nleft: {trocar_F_m: [0.5, 0.1, 0.35]}\n",
                   "t.yaml");
  EXPECT_EQ(c.rcm.effective_tau_s(), 0.0);
  EXPECT_EQ(c.rcm.effective_dead_time_s(), 0.0);
  EXPECT_DOUBLE_EQ(c.left.trocar_F_m[1], 0.1);
  EXPECT_DOUBLE_EQ(c.right.trocar_F_m[1], 0.0);
}

TEST(FollowerConfig, BadValuesNameTheKey) {
  EXPECT_NE(error_of("rcm: {tau: 0.2}\n").find("rcm.tau"), std::string::npos);  // unknown key
  EXPECT_NE(error_of("adapter: {scale: 3}\n").find("adapter.scale"), std::string::npos);
  EXPECT_NE(error_of("rcm: {clik_gain_per_s: 2000}\n").find("rcm.clik_gain_per_s"),
            std::string::npos);
  EXPECT_NE(
      error_of("right: {alignment_F_W: [2, 0, 0, 0, 1, 0, 0, 0, 1]}\n").find("right.alignment_F_W"),
      std::string::npos);
  EXPECT_NE(error_of("left: {depth_max_m: 0.5}\n").find("left.depth_max_m"), std::string::npos);
  EXPECT_NE(error_of("right: {port_F_xyzw: [1, 1, 0, 0]}\n").find("right.port_F_xyzw"),
            std::string::npos);
  EXPECT_EQ(error_of(""), "");
}

}  // namespace
}  // namespace openmaster::follower
