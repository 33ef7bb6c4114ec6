// The endpoint configuration (follower/endpoint.hpp): bad values are errors that name the file
// and the key, and "<side>" in a topic becomes the arm's side.

#include <gtest/gtest.h>

#include <string>

#include "core/config.hpp"
#include "follower/endpoint.hpp"

namespace {

using openmaster::core::ConfigError;
using openmaster::follower::Ros2JointConfig;
using openmaster::follower::validate;

std::string error_of(const Ros2JointConfig& c) {
  try {
    validate(c, "follower.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(EndpointConfig, DefaultsAreValid) { EXPECT_EQ(error_of(Ros2JointConfig{}), ""); }

TEST(EndpointConfig, BadValuesNameTheFileAndTheKey) {
  Ros2JointConfig c;
  c.joint_names.pop_back();
  EXPECT_EQ(error_of(c),
            "follower.yaml: ros2_joint.joint_names: expected 7 names (FR3 joints 1..7), got 6");
  c = {};
  c.joint_names[4] = c.joint_names[1];
  EXPECT_EQ(error_of(c), "follower.yaml: ros2_joint.joint_names: 'fr3_joint2' appears twice");
  c = {};
  c.jaw_joint = "fr3_joint7";
  EXPECT_EQ(error_of(c), "follower.yaml: ros2_joint.jaw_joint: 'fr3_joint7' is also an arm joint");
  c = {};
  c.feedback_timeout_s = 5.0;
  EXPECT_NE(error_of(c).find("ros2_joint.feedback_timeout_s: expected [0.002, 1] s"),
            std::string::npos);
  c = {};
  c.divergence_max_rad = 0.0;
  EXPECT_NE(error_of(c).find("ros2_joint.divergence_max_rad: expected (0, 1] rad"),
            std::string::npos);
  c = {};
  c.feedback_topic = c.command_topic;
  EXPECT_NE(error_of(c).find("ros2_joint.feedback_topic: must differ from command_topic"),
            std::string::npos);
}

TEST(EndpointConfig, SideInTopicsBecomesTheArmsSide) {
  EXPECT_EQ(openmaster::follower::topic_for_side("/x/<side>/y", true), "/x/right/y");
  EXPECT_EQ(openmaster::follower::topic_for_side("/x/<side>/y/<side>", false), "/x/left/y/left");
}

}  // namespace
